"""`gcs mission import FILE.plan` and `gcs mission export MISSION.json --plan`: QGroundControl
.plan files <-> our mission files, through the same functions as the web API.

    gcs mission import survey.plan --out survey.json
    gcs mission export examples/thesis-circle.json --plan --out thesis-circle.plan

Without --out the converted document goes to stdout; with --json one JSON object is printed
(`ok`, the document, the origin, the notes). Exit status: 0 converted; 2 bad input (the file
cannot be read or converted, or the mission is not valid), with every problem and its
location (`problems`: [{"loc", "msg"}], the `gcs` --json error shape of gcs.cli.output).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from common.atomic_write import atomic_write_text
from contract.geodetic import GeodeticError, parse_origin
from gcs.cli.output import EXIT_BAD_INPUT, EXIT_OK, emit_json, emit_problems
from gcs.mission.io import load_mission, mission_to_dict
from gcs.mission.plan_export import export_origin, mission_to_plan
from gcs.mission.plan_format import PlanFormatError
from gcs.mission.plan_import import import_plan, plan_from_json
from gcs.mission.validation import Problem, ProblemsError


def register(msub: argparse._SubParsersAction) -> None:
    """Add `import` and `export` to the `gcs mission` subcommands."""
    p = msub.add_parser("import", help="convert a QGroundControl .plan into a mission file")
    p.add_argument("file", type=Path, help="the .plan file")
    p.add_argument("--out", type=Path, default=None, metavar="MISSION.json",
                   help="write the mission here (atomically); default: stdout")
    p.add_argument("--name", default=None, help="mission name (default 'imported plan')")
    p.add_argument("--use-plan-speeds", action="store_true",
                   help="apply the plan's hoverSpeed and DO_CHANGE_SPEED items "
                   "(default: the thesis speed, 0.2 m/s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_import)

    p = msub.add_parser("export", help="convert a mission file into a QGroundControl .plan")
    p.add_argument("file", type=Path, help="the mission file (streamline.mission/1)")
    p.add_argument("--plan", action="store_true", required=True,
                   help="export as a QGroundControl .plan (the only export format)")
    p.add_argument("--out", type=Path, default=None, metavar="FILE.plan",
                   help="write the .plan here (atomically); default: stdout")
    p.add_argument("--home", default=None, metavar="LAT,LON,ALT",
                   help="plannedHomePosition, degrees and metres AMSL (default: the mission's "
                   "home, else PX4 SITL's)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_export)


def _fail(args: argparse.Namespace, command: str, problems: list[Problem],
          source: str | None = None) -> int:
    """Report every problem (one JSON object with --json, else lines on stderr); exit 2."""
    return emit_problems(f"mission {command}", problems, json_mode=args.json,
                         code=EXIT_BAD_INPUT, source=source, file=str(args.file))


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanFormatError([Problem("", f"cannot read the file: {exc.strerror or exc}")],
                              source=str(path)) from None
    except UnicodeDecodeError as exc:
        raise PlanFormatError([Problem("", f"not UTF-8 text: {exc.reason}")],
                              source=str(path)) from None


def _dump(doc: Any) -> str:
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def _write(args: argparse.Namespace, command: str, doc: Any) -> int | None:
    """Write ``doc`` to --out (None when done, else the exit status of the failure)."""
    try:
        atomic_write_text(args.out, _dump(doc))
    except OSError as exc:
        return _fail(args, command, [Problem("--out", f"cannot write: {exc.strerror or exc}")])
    return None


def cmd_import(args: argparse.Namespace) -> int:
    """Convert the .plan and validate the mission; write it to --out or stdout."""
    try:
        plan = plan_from_json(_read_text(args.file))
        imported = import_plan(plan, name=args.name, use_plan_speeds=args.use_plan_speeds)
    except ProblemsError as exc:  # PlanFormatError (conversion) or MissionError (validation)
        return _fail(args, "import", exc.problems, str(args.file))
    if args.out is not None and (failed := _write(args, "import", imported.canonical)):
        return failed
    if args.json:
        emit_json({"ok": True, "file": str(args.file), "format": "plan",
                   "out": str(args.out) if args.out is not None else None,
                   "mission": imported.canonical, "origin": imported.origin_dict(),
                   "notes": imported.notes})
        return EXIT_OK
    for note in imported.notes:
        sys.stderr.write(f"note: {note}\n")
    if args.out is None:
        sys.stdout.write(_dump(imported.canonical))
    else:
        n = len(imported.canonical["segments"])
        sys.stdout.write(f"OK {args.file} -> {args.out}: {imported.canonical['name']!r}, "
                         f"{n} segment{'s' if n != 1 else ''}, {len(imported.notes)} note"
                         f"{'s' if len(imported.notes) != 1 else ''}\n")
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    """Validate the mission and convert it to a .plan; write it to --out or stdout."""
    try:
        mission = mission_to_dict(load_mission(args.file))
    except ProblemsError as exc:
        return _fail(args, "export", exc.problems, str(args.file))
    lat = lon = alt = None
    if args.home is not None:
        try:
            home = parse_origin(args.home)
        except GeodeticError as exc:
            return _fail(args, "export", [Problem("--home", str(exc).removeprefix("origin: "))])
        lat, lon, alt = home.lat_deg, home.lon_deg, home.alt_m
    try:
        origin = export_origin(mission, lat, lon, alt)
        doc = mission_to_plan(mission, origin)
    except PlanFormatError as exc:
        return _fail(args, "export", exc.problems, str(args.file))
    if args.out is not None and (failed := _write(args, "export", doc)):
        return failed
    if args.json:
        emit_json({"ok": True, "file": str(args.file), "format": "plan",
                   "out": str(args.out) if args.out is not None else None,
                   "origin": {"lat_deg": origin.lat_deg, "lon_deg": origin.lon_deg,
                              "alt_m": origin.alt_m},
                   "plan": doc})
        return EXIT_OK
    if args.out is None:
        sys.stdout.write(_dump(doc))
    else:
        n = len(doc["mission"]["items"])
        sys.stdout.write(f"OK {args.file} -> {args.out}: {n} item{'s' if n != 1 else ''}, "
                         f"home {origin.lat_deg:.7f}, {origin.lon_deg:.7f}, "
                         f"{origin.alt_m:g} m\n")
    return EXIT_OK
