"""`gcs scenario sweep FILE`: fly a sweep (docs/sweeps.md), write rows, tables and the envelope.

    gcs scenario sweep sweeps/gust-envelope.json --jobs 2 --out out/sweeps/gust
    gcs scenario sweep sweeps/gust-envelope.json --fine --engine ray --address auto
    gcs scenario sweep sweeps/gust-envelope.json --resume        # after a kill: the rest

Exit status: 0 every run flown (collisions are results, not failures); 1 a run could not be
flown (an ``error`` row) or the engine failed; 2 bad input (invalid sweep file with every
problem located, bad option, an output folder holding another sweep). Progress (rate, ETA)
goes to stderr; ``--json`` prints exactly one JSON object (the summary) on stdout.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from gcs.cli.output import emit_json

DEFAULT_OUT = Path("out") / "sweeps"


def register_sweep(ss: argparse._SubParsersAction) -> None:
    """Add `gcs scenario sweep` to the scenario subcommands."""
    p = ss.add_parser("sweep", help="fly a scenario over a grid of changes: safety envelopes",
                      description="Fly every cell of a streamline.sweep/1 file with every "
                      "controller it lists, one row per run in <out>/rows.jsonl as each "
                      "completes, then the per-controller tables and the envelope report.")
    p.add_argument("sweep", type=Path, metavar="FILE", help="a streamline.sweep/1 file")
    p.add_argument("--engine", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray tasks (pip install "
                   "'streamline-gcs[sweep]')")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="Ray cluster address (default $RAY_ADDRESS, else a local Ray)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes / local Ray CPUs (default: the CPU count)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help=f"output folder (default {DEFAULT_OUT}/<sweep name>[-fine])")
    p.add_argument("--resume", action="store_true",
                   help="go on with the runs not yet in DIR/rows.jsonl")
    p.add_argument("--fine", action="store_true", help="the sweep's fine (cluster) grid")
    p.add_argument("--no-report", action="store_true", help="rows only, no tables or figures")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_sweep)


def _problems(args: argparse.Namespace, problems: list[tuple[str, str]], head: str) -> int:
    if args.json:
        emit_json({"ok": False, "problems": [{"loc": loc, "msg": msg} for loc, msg in problems]})
    else:
        sys.stderr.write(f"gcs scenario sweep: {head}\n")
        for loc, msg in problems:
            sys.stderr.write(f"  {loc}: {msg}\n" if loc else f"  {msg}\n")
    return 2


def cmd_sweep(args: argparse.Namespace) -> int:
    """`gcs scenario sweep`."""
    from gcs.scenario.sweep import SweepError, load_sweep
    from gcs.scenario.sweep.cells import check_cells
    from gcs.scenario.sweep.engines import EngineError, make_engine
    from gcs.scenario.sweep.runner import SweepStateError, run_sweep

    if args.jobs is not None and args.jobs < 1:
        return _problems(args, [("--jobs", f"must be >= 1 (got {args.jobs})")], "bad option")
    try:
        sweep = load_sweep(args.sweep, fine=args.fine)
    except SweepError as exc:
        # a problem of the file as a whole is located at the file as given
        return _problems(args, [(p.location or str(args.sweep), p.message)
                                for p in exc.problems],
                         str(exc).splitlines()[0])
    bad = check_cells(sweep)
    if bad:
        return _problems(args, bad, f"{args.sweep}: cells that are not valid scenarios")
    out = args.out or DEFAULT_OUT / (sweep.name + ("-fine" if args.fine else ""))
    try:
        engine = make_engine(args.engine, args.jobs, args.address)
    except EngineError as exc:
        return _problems(args, [("--engine", str(exc))], "engine unavailable")
    if not args.json:
        sys.stderr.write(f"{sweep.name}: {sweep.n_cells} cells, {sweep.n_runs} runs, engine "
                         f"{engine.name} ({engine.workers} workers) -> {out}\n")
    bar = SweepProgress(sweep.n_runs, enabled=not args.json)
    started = time.monotonic()
    try:
        result = run_sweep(sweep, engine, out, args.resume, _StartAt(bar))
    except SweepStateError as exc:
        bar.close()
        return _problems(args, [("--out", str(exc))], "output folder")
    except EngineError as exc:
        bar.close()
        return _problems(args, [("--engine", str(exc))], "engine failed")
    bar.close()
    summary: dict[str, Any] = {"ok": True, "sweep": sweep.name, "out": str(out),
                               "runs": result.total, "flown": result.flown,
                               "resumed": result.resumed,
                               "wall_s": round(time.monotonic() - started, 1),
                               "engine": engine.name, "workers": engine.workers}
    if not args.no_report:
        from gcs.scenario.sweep.envelope import write_results

        summary.update(write_results(sweep, result.rows, Path(out)))
    errors = sum(1 for r in result.rows if r["outcome"] == "error")
    summary["errors"] = errors
    summary["ok"] = errors == 0
    if args.json:
        emit_json(summary)
    else:
        _print(summary)
    return 0 if errors == 0 else 1


def _print(s: dict[str, Any]) -> None:
    w = sys.stdout.write
    w(f"{s['sweep']}: {s['runs']} runs ({s['flown']} flown now, {s['resumed']} from before) "
      f"in {s['wall_s']} s; errors {s['errors']}\n")
    for c, v in s.get("controllers", {}).items():
        w(f"  {c:10s} collision rate {100 * v['collision_rate']:5.1f} % "
          f"({v['collisions']}/{v['runs']}); min clearance {v['min_clearance_m']} m\n")
    for line in s.get("boundaries_text", []):
        w(f"  {line}\n")
    for f in s.get("files", []):
        w(f"wrote {f}\n")


class _StartAt:
    """Tells the progress bar how many rows came from before (first call) then forwards."""

    def __init__(self, bar: SweepProgress):
        self.bar = bar
        self.first = True

    def __call__(self, done: int, total: int, row: dict[str, Any]) -> None:
        if self.first:
            self.first = False
            self.bar.already = done - 1
            self.bar.total = total
        self.bar(done, total, row)


class SweepProgress:
    """Redraws ``[done/total] rate runs/min, ETA, counts`` on stderr (silent if disabled)."""

    def __init__(self, total: int, already: int = 0, enabled: bool = True, width: int = 24):
        self.total = max(total, 1)
        self.already = already
        self.enabled = enabled
        self.width = width
        self.t0 = time.monotonic()
        self.counts: dict[str, int] = {}

    def __call__(self, done: int, total: int, row: dict[str, Any]) -> None:
        """One more row (runner.ProgressFn)."""
        self.counts[row["outcome"]] = self.counts.get(row["outcome"], 0) + 1
        if not self.enabled:
            return
        el = max(time.monotonic() - self.t0, 1e-9)
        flown = done - self.already
        rate = flown / el * 60.0
        eta = (total - done) / (flown / el) if flown else float("nan")
        frac = done / max(total, 1)
        bar = "#" * int(frac * self.width) + "-" * (self.width - int(frac * self.width))
        counts = " ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        sys.stderr.write(f"\r[{bar}] {done}/{total} {rate:5.1f} runs/min ETA "
                         f"{_hms(eta)} | {counts}\x1b[K")
        sys.stderr.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _hms(s: float) -> str:
    if s != s:  # nan
        return "--:--"
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else \
        f"{s // 60:02d}:{s % 60:02d}"
