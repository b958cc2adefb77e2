"""`gcs mission ...`: validate a mission file, evaluate its field, fly it kinematically;
import / export QGroundControl .plan files (:mod:`gcs.cli.mission_plan_cmd`)."""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter

from gcs.cli import mission_plan_cmd
from gcs.cli.output import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    Progress,
    emit_json,
    emit_problems,
    fail,
    input_file_problem,
)
from gcs.mission.field import field_at
from gcs.mission.geometry import compile_path
from gcs.mission.io import load_mission, mission_summary
from gcs.mission.kinematic import fly_kinematic
from gcs.mission.model import Mission
from gcs.mission.validation import DEFAULT_LIMITS, MissionError, ValidationLimits


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs mission {validate,field,fly-kinematic,import,export}`."""
    parser = sub.add_parser(
        "mission", help="mission files: validate, field, fly-kinematic, import/export .plan")
    msub = parser.add_subparsers(dest="mission_command", metavar="SUBCOMMAND")
    parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])

    p = msub.add_parser("validate", help="check a mission file; list every problem")
    p.add_argument("file")
    p.add_argument("--max-speed", type=float, default=DEFAULT_LIMITS.max_speed_m_s,
                   metavar="M_S", help="speed limit for eta_trav and eta_conv [m/s] "
                   f"(default {DEFAULT_LIMITS.max_speed_m_s})")
    p.add_argument("--gap-tolerance", type=float, default=DEFAULT_LIMITS.gap_tolerance_m,
                   metavar="M", help="allowed gap between consecutive segments [m] "
                   f"(default {DEFAULT_LIMITS.gap_tolerance_m})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_validate)

    p = msub.add_parser("field", help="the velocity field at a point (one JSON object)")
    p.add_argument("file")
    p.add_argument("--at", required=True, metavar="N,E,D", help="point [m, local NED]")
    p.add_argument("--segment", type=int, default=None, metavar="I",
                   help="segment index (default: the nearest segment)")
    p.add_argument("--json", action="store_true", help="accepted; the output is always JSON")
    p.set_defaults(func=cmd_field)

    p = msub.add_parser("fly-kinematic", help="fly x' = V(x) through the mission; summary")
    p.add_argument("file")
    p.add_argument("--dt", type=float, default=0.02, metavar="S", help="step [s]")
    p.add_argument("--max-time", type=float, default=None, metavar="S",
                   help="give up after this long [s] (default: 3x nominal + 60 s)")
    p.add_argument("--start", default=None, metavar="N,E,D",
                   help="start point [m, NED] (default: the mission start)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_fly_kinematic)

    mission_plan_cmd.register(msub)


def _parse_point(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise ValueError(f"expected three numbers N,E,D, got {text!r}")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ValueError(f"expected three numbers N,E,D, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"the point must be finite, got {text!r}")
    return values  # type: ignore[return-value]


def _fail(args: argparse.Namespace, loc: str, message: str, code: int = EXIT_BAD_INPUT) -> int:
    return fail(f"mission {args.mission_command}", loc, message, json_mode=_json(args),
                code=code, file=str(args.file))


def _json(args: argparse.Namespace) -> bool:
    return bool(getattr(args, "json", False)) or args.mission_command == "field"


def _invalid(args: argparse.Namespace, exc: MissionError, code: int) -> int:
    """Every validation problem of the mission file, located; exit ``code``."""
    return emit_problems(f"mission {args.mission_command}", exc.problems, json_mode=_json(args),
                         code=code, source=str(args.file), file=str(args.file))


def _unreadable(args: argparse.Namespace) -> int | None:
    """Exit 2 (bad input) when the mission file cannot be read, else None."""
    missing = input_file_problem(args.file, "file")
    if missing is None:
        return None
    return emit_problems(f"mission {args.mission_command}", [missing], json_mode=_json(args),
                         file=str(args.file))


def _load(args: argparse.Namespace, limits: ValidationLimits | None = None) -> Mission:
    return load_mission(args.file, limits)


def cmd_validate(args: argparse.Namespace) -> int:
    """Exit 0 with a one-line summary when valid; 1 with every problem when the mission is
    not valid (the check failed); 2 when the file cannot be read or an option is bad."""
    try:
        limits = ValidationLimits(max_speed_m_s=args.max_speed,
                                  max_convergence_speed_m_s=args.max_speed,
                                  gap_tolerance_m=args.gap_tolerance)
    except ValueError as exc:
        return _fail(args, "--max-speed/--gap-tolerance", str(exc))
    if (code := _unreadable(args)) is not None:
        return code
    try:
        mission = _load(args, limits)
    except MissionError as exc:
        if args.json:
            return emit_problems("mission validate", exc.problems, json_mode=True,
                                 code=EXIT_FAILED, source=str(args.file), file=args.file,
                                 valid=False)
        sys.stdout.write(str(exc) + "\n")
        return EXIT_FAILED
    summary = mission_summary(mission)
    if args.json:
        emit_json({"ok": True, "file": args.file, "valid": True, "summary": summary,
                   "problems": []})
        return 0
    kinds = ", ".join(f"{n} {k}{'s' if n > 1 else ''}"
                      for k, n in Counter(summary["kinds"]).items())
    n_seg = summary["segments"]
    sys.stdout.write(
        f"OK {args.file}: {summary['name']!r}, {n_seg} segment{'s' if n_seg != 1 else ''} "
        f"({kinds}), {summary['length_m']:.2f} m, nominal {summary['nominal_time_s']:.1f} s, "
        f"{summary['obstacles']} obstacle{'s' if summary['obstacles'] != 1 else ''}, "
        f"finish {summary['finish']}\n")
    return 0


def cmd_field(args: argparse.Namespace) -> int:
    """Print the field at --at on --segment (or the nearest segment) as one JSON object."""
    try:
        point = _parse_point(args.at)
    except ValueError as exc:
        return _fail(args, "--at", str(exc))
    if (code := _unreadable(args)) is not None:
        return code
    try:
        mission = _load(args)
    except MissionError as exc:
        return _invalid(args, exc, EXIT_BAD_INPUT)
    path = compile_path(mission)
    if args.segment is None:
        index, _ = path.nearest_segment(point)
        chosen = "nearest"
    else:
        index, chosen = args.segment, "given"
        if not 0 <= index < len(path):
            return _fail(args, "--segment", f"{index} is out of range (the mission has "
                         f"{len(path)} segments, 0..{len(path) - 1})")
    seg = path.segments[index]
    sample = field_at(seg, point)
    out = {"ok": True, "file": args.file, "at": list(point), "segment_index": index,
           "segment_kind": seg.kind, "segment_chosen": chosen,
           "speed_m_s": math.sqrt(sum(v * v for v in sample.vel_ned_m_s))}
    out.update(sample.to_dict())
    emit_json(out)
    return 0


def cmd_fly_kinematic(args: argparse.Namespace) -> int:
    """Fly the mission kinematically with a progress bar; print a summary."""
    start = None
    if args.start is not None:
        try:
            start = _parse_point(args.start)
        except ValueError as exc:
            return _fail(args, "--start", str(exc))
    if not (math.isfinite(args.dt) and args.dt > 0.0):
        return _fail(args, "--dt", f"must be > 0, got {args.dt}")
    if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
        return _fail(args, "--max-time", f"must be > 0, got {args.max_time}")
    if (code := _unreadable(args)) is not None:
        return code
    try:
        mission = _load(args)
    except MissionError as exc:
        return _invalid(args, exc, EXIT_BAD_INPUT)
    progress = Progress(1.0, label=f"flying {mission.name!r}", enabled=not args.json)

    def on_step(t_s: float, out) -> None:
        progress.update(out.mission_progress, f"t={t_s:6.1f} s seg {out.segment_index}")

    try:
        result = fly_kinematic(mission, dt_s=args.dt, start_ned_m=start,
                               max_time_s=args.max_time, on_step=on_step, record=False)
    finally:
        progress.close()
    summary = result.summary()
    if args.json:
        emit_json({"ok": True, "file": args.file, **summary})
        return 0 if result.ended != "timeout" else EXIT_FAILED
    planned = {i: s.duration_s for i, s in enumerate(mission.segments) if s.type == "hover"}
    lines = [
        f"{mission.name}: {result.ended} after {result.duration_s:.2f} s "
        f"({result.steps} steps of {result.dt_s:g} s)",
        "segments visited: " + " -> ".join(str(i) for i in result.segments_visited),
        f"distance to the active segment: max {result.max_distance_m:.4f} m, "
        f"RMS {result.rms_distance_m:.4f} m",
    ]
    for i, held in result.hover_times_s.items():
        lines.append(f"hover segment {i}: held {held:.2f} s (planned {planned[i]:.2f} s)")
    if result.min_obstacle_clearance_m is not None:
        verdict = "COLLISION" if result.collided else "clear"
        lines.append(f"closest approach to an obstacle: {result.min_obstacle_clearance_m:.3f} m "
                     f"({verdict})")
    fp = result.final_pos_ned_m
    lines.append(f"final position [m NED]: ({fp[0]:.3f}, {fp[1]:.3f}, {fp[2]:.3f})")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0 if result.ended != "timeout" else EXIT_FAILED
