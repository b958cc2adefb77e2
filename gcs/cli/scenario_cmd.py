"""`gcs scenario list|run|report|sweep`: the thesis experiments as headless scenarios.

    gcs scenario list
    gcs scenario run wind-gust-circle                      # every controller it lists
    gcs scenario run all --controller trajectory --json
    gcs scenario run my-scenario.json --transport mavlink --out out/mine
    gcs scenario report                                    # runs all, writes docs/results/
    gcs scenario sweep sweeps/gust-envelope.json --jobs 2  # envelope (docs/sweeps.md)

Exit status (run, report): 0 every expectation met; 1 an expectation failed or a run could
not be carried out; 2 bad input (unknown scenario, invalid file, bad option). Sweep: 0 every
run flown, 1 a run could not be flown (an error row), 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from gcs.cli.output import Progress, emit_json, emit_problems, problem
from gcs.scenario.model import CONTROLLERS, TRANSPORTS

DEFAULT_OUT = Path("out") / "scenarios"
DEFAULT_REPORT_DIR = Path("docs") / "results"


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs scenario` and its subcommands."""
    p = sub.add_parser("scenario", help="thesis experiments as headless regression scenarios",
                       description="List, run and report scenarios (mission + world + schedule "
                       "+ expectations, see docs/scenarios.md).")
    ss = p.add_subparsers(dest="scenario_command", metavar="SUBCOMMAND")

    lp = ss.add_parser("list", help="the built-in scenarios")
    lp.add_argument("--json", action="store_true", help="print one JSON object")
    lp.set_defaults(func=cmd_list)

    rp = ss.add_parser("run", help="run scenarios and check their expectations",
                       description="Run NAME (built-in), FILE (any scenario file) or 'all' for "
                       "every controller the scenario lists (or those given), write metrics "
                       "and figures under --out, exit 1 if an expectation fails.")
    rp.add_argument("scenario", metavar="NAME|FILE|all")
    _common(rp)
    rp.add_argument("--transport", choices=TRANSPORTS, default="inprocess",
                    help="in-process lockstep simulator (default, fast) or MAVLink to "
                    "`python -m sim_bridge` (real time)")
    rp.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                    help=f"output folder (default {DEFAULT_OUT})")
    rp.add_argument("--no-plots", action="store_true", help="metrics only, no figures")
    rp.set_defaults(func=cmd_run)

    gp = ss.add_parser("report", help="run the scenarios and write docs/results/report.md",
                       description="Run scenarios in-process (every listed controller) and "
                       "write a Markdown report with the scenarios x controllers table and "
                       "the figures.")
    gp.add_argument("scenario", nargs="?", default="all", metavar="NAME|FILE|all")
    _common(gp)
    gp.add_argument("--out", type=Path, default=DEFAULT_REPORT_DIR, metavar="DIR",
                    help=f"report folder (default {DEFAULT_REPORT_DIR})")
    gp.add_argument("--mavlink", action="store_true",
                    help="also fly the scenarios that list the MAVLink transport over MAVLink")
    gp.add_argument("--curated", type=Path, default=None, metavar="DIR",
                    help="also write the small comparison figures the README links (e.g. "
                    "docs/results/curated)")
    gp.set_defaults(func=cmd_report)

    from gcs.cli.sweep_cmd import register_sweep

    register_sweep(ss)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", action="append", choices=CONTROLLERS, default=None,
                   help="only this controller (repeatable; default: those the scenario lists)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the "
                   "scenario's own)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _fail(args: argparse.Namespace, message: str, code: int = 2,
          problems: list[Any] | None = None) -> int:
    """Bad input (exit 2): the located problems (or ``message`` at "scenario") in the CLI's
    one error shape (gcs.cli.output.emit_problems)."""
    items = ([problem(p.location or "scenario", p.message) for p in problems] if problems
             else [problem("scenario", message)])
    return emit_problems("scenario", items, json_mode=getattr(args, "json", False), code=code)


def _load(spec: str) -> list[Any]:
    from gcs.scenario.loader import load_scenario, resolve

    paths = resolve(spec)
    for p in paths:
        _refuse_mission(p)
    return [load_scenario(p) for p in paths]


def _refuse_mission(path: Path) -> None:
    """A mission file (streamline.mission/1 or a QGC .plan) given where a scenario belongs:
    say so, and report it against the mission schema (ScenarioError)."""
    import json

    from gcs.mission.io import load_mission
    from gcs.mission.validation import MissionError, Problem
    from gcs.scenario.loader import ScenarioError

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return  # the scenario loader reports it
    is_plan = isinstance(data, dict) and data.get("fileType") == "Plan"
    if not (isinstance(data, dict) and (data.get("schema") == "streamline.mission/1"
                                        or is_plan)):
        return
    kind = "a QGroundControl .plan" if is_plan else "a mission (streamline.mission/1)"
    head = Problem("schema", f"{path} is {kind}, not a scenario (streamline.scenario/1): "
                   "fly it with `gcs fly`, or give it as a scenario's \"mission\" "
                   "(docs/scenarios.md)")
    try:
        if not is_plan:
            load_mission(path)
        found: list[Problem] = []
    except MissionError as exc:
        found = [Problem("mission" + (f".{p.location}" if p.location else ""), p.message)
                 for p in exc.problems]
    if found:
        head = Problem(head.location, head.message + f"; as a mission it has {len(found)} "
                       "problem(s), listed below")
    else:
        head = Problem(head.location, head.message + "; as a mission it is valid")
    raise ScenarioError([head, *found], str(path))


def cmd_list(args: argparse.Namespace) -> int:
    """`gcs scenario list`."""
    from gcs.scenario.loader import ScenarioError, builtin_scenarios, load_scenario

    rows = []
    for path in builtin_scenarios():
        try:
            sc = load_scenario(path)
            rows.append({"name": sc.name, "title": sc.title, "thesis": sc.thesis,
                         "vehicle": sc.vehicle, "controllers": list(sc.controllers),
                         "transports": list(sc.transports), "file": str(path)})
        except ScenarioError as exc:
            rows.append({"name": path.stem, "file": str(path), "error": str(exc)})
    if args.json:
        emit_json({"ok": all("error" not in r for r in rows), "scenarios": rows})
        return 0
    for r in rows:
        if "error" in r:
            sys.stdout.write(f"{r['name']:30s} INVALID: {r['error']}\n")
            continue
        sys.stdout.write(f"{r['name']:30s} {r['title']}\n{'':30s} controllers "
                         f"{', '.join(r['controllers'])}; transports "
                         f"{', '.join(r['transports'])}; {r['vehicle']}\n")
    return 0


def _plan(scenarios: list[Any], controllers: list[str] | None, transport: str,
          strict: bool) -> tuple[list[tuple[Any, str, str]], list[str]]:
    plan, skipped = [], []
    for sc in scenarios:
        if transport not in sc.transports:
            skipped.append(f"{sc.name}: does not list the {transport} transport")
            continue
        for c in controllers or list(sc.controllers):
            if c not in sc.controllers:
                skipped.append(f"{sc.name}: does not list controller {c}")
            elif transport == "mavlink" and c == "geometric":
                skipped.append(f"{sc.name}: geometric is in-process only")
            else:
                plan.append((sc, c, transport))
    if strict and not plan:
        raise ValueError("nothing to run: " + "; ".join(skipped))
    return plan, skipped


def _execute(plan: list[tuple[Any, str, str]], seed: int | None, out: Path, plots: bool,
             quiet: bool) -> list[Any]:
    from gcs.scenario.run import run_scenario

    results = []
    for k, (sc, ctl, transport) in enumerate(plan):
        label = f"[{k + 1}/{len(plan)}] {sc.name} {ctl} {transport}"
        bar = Progress(sc.end_s, label, enabled=not quiet)
        t0 = time.monotonic()
        r = run_scenario(sc, ctl, transport, seed, out, plots,
                         progress=lambda t, phase, b=bar: b.update(t, f"t={t:5.1f} s {phase}"))
        bar.close()
        results.append(r)
        if not quiet:
            sys.stderr.write(f"{label}: {_line(r)} ({time.monotonic() - t0:.1f} s)\n")
    return results


def _line(r: Any) -> str:
    if r.error:
        return f"ERROR {r.error.splitlines()[0]}"
    failed = [c.requirement + f" (got {c.value})" for c in r.checks if not c.passed]
    m = r.metrics
    what = "collision" if m.get("collision") else "no collision"
    return ("PASS" if r.passed else "FAIL") + f": {what}" + (
        "; failed: " + "; ".join(failed) if failed else "")


def cmd_run(args: argparse.Namespace) -> int:
    """`gcs scenario run`."""
    from gcs.scenario.loader import ScenarioError

    try:
        scenarios = _load(args.scenario)
        plan, skipped = _plan(scenarios, args.controller, args.transport, strict=True)
    except ScenarioError as exc:
        return _fail(args, str(exc), problems=exc.problems)
    except ValueError as exc:
        return _fail(args, str(exc))
    if not args.json:
        for s in skipped:
            sys.stderr.write(f"skipped: {s}\n")
    results = _execute(plan, args.seed, args.out, not args.no_plots, args.json)
    ok = all(r.passed for r in results)
    if args.json:
        emit_json({"ok": ok, "runs": [r.to_dict() for r in results], "skipped": skipped,
                   "out": str(args.out)})
    else:
        for r in results:
            sys.stdout.write(f"{r.scenario:30s} {r.controller:10s} {r.transport:9s} "
                             f"{_line(r)}\n")
            for what, path in r.files.items():
                sys.stdout.write(f"  wrote {what:10s} {path}\n")
        sys.stdout.write(f"outputs: {args.out}\n")
    return 0 if ok else 1


def cmd_report(args: argparse.Namespace) -> int:
    """`gcs scenario report`."""
    from gcs.scenario.loader import ScenarioError
    from gcs.scenario.report import write_report

    try:
        scenarios = _load(args.scenario)
        plan, _ = _plan(scenarios, args.controller, "inprocess", strict=True)
        if args.mavlink:
            extra, _ = _plan(scenarios, args.controller, "mavlink", strict=False)
            plan += extra
    except ScenarioError as exc:
        return _fail(args, str(exc), problems=exc.problems)
    except ValueError as exc:
        return _fail(args, str(exc))
    results = _execute(plan, args.seed, args.out, True, args.json)
    path = write_report(results, scenarios, args.out)
    curated = []
    if args.curated is not None:
        from gcs.scenario.report import write_curated

        curated = [str(p) for p in write_curated(results, args.curated)]
    ok = all(r.passed for r in results)
    if args.json:
        emit_json({"ok": ok, "report": str(path), "curated": curated,
                   "runs": [r.to_dict() for r in results]})
    else:
        sys.stdout.write(f"report: {path} ({sum(r.passed for r in results)} of "
                         f"{len(results)} runs passed)\n")
        for p in curated:
            sys.stdout.write(f"curated: {p}\n")
    return 0 if ok else 1
