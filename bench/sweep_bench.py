"""Sweep engines on this machine: runs per minute local vs Ray, Ray's overhead per task, and
the projected wall time of the --fine gust sweep on a cluster.

1. A sample of ``--runs`` runs spread over the --fine grid of sweeps/gust-envelope.json
   (every k-th run, so short and long gusts, both vehicles and all controllers are in it) is
   flown by the local engine with ``--jobs`` worker processes and by a local Ray with the
   same number of CPUs (started for the bench; its start-up time is reported apart). Runs
   per minute = runs / wall time of the engine's run (start-up excluded); the two engines'
   rows must be identical (wall time and version aside).
2. Ray's overhead per task: ``--noop`` tasks that return at once, submitted together to the
   same Ray; (wall time x CPUs) / tasks = the CPU time Ray spends per task beyond the work.
3. Projection: the --fine gust sweep's runs x the measured per-run cost [s] / ``--cores``
   cores, plus Ray's overhead per task x runs / cores. The per-run cost is the mean CPU time
   of a run's worker process (one core of this machine, the runs' own work, independent of
   how busy the machine was); the mean wall time per run here is reported beside it with
   ``load_avg_1min`` (a busy machine inflates the wall time, not the CPU time).

    python -m bench.sweep_bench [--json] [--runs 6] [--jobs 2] [--cores 100] [--noop 200]
        [--no-ray]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
GUST_SWEEP = ROOT / "sweeps" / "gust-envelope.json"


def _noop(i: int) -> int:
    return i


def sample_runs(n: int) -> tuple[list[Any], Any]:
    """``n`` runs spread evenly over the fine gust sweep, and the sweep."""
    from gcs.scenario.sweep import load_sweep
    from gcs.scenario.sweep.cells import runs
    from gcs.scenario.sweep.runner import software_version

    sweep = load_sweep(GUST_SWEEP, fine=True)
    step = max(1, sweep.n_runs // n)
    every = list(runs(sweep, software_version()))
    return every[::step][:n], sweep


def _fly(engine: Any, todo: list[Any]) -> tuple[list[dict[str, Any]], float]:
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    engine.run(todo, rows.append)
    return rows, time.perf_counter() - t0


def ray_overhead(n: int, cpus: int) -> dict[str, Any]:
    """Per-task overhead of Ray [ms]: n no-op tasks on an initialised Ray."""
    import ray

    task = ray.remote(num_cpus=1)(_noop)
    ray.get([task.remote(i) for i in range(min(n, 20))])  # warm the workers
    t0 = time.perf_counter()
    ray.get([task.remote(i) for i in range(n)])
    wall = time.perf_counter() - t0
    return {"noop_tasks": n, "noop_wall_s": round(wall, 3),
            "overhead_per_task_ms": round(1000.0 * wall * cpus / n, 2)}


def run(n_runs: int = 6, jobs: int = 2, cores: int = 100, noop: int = 200,
        use_ray: bool = True) -> dict[str, Any]:
    """The measurements above; returns one JSON-able dict."""
    from gcs.scenario.sweep.engines import EngineError, LocalEngine, RayEngine
    from gcs.scenario.sweep.worker import comparable

    todo, fine = sample_runs(n_runs)
    out: dict[str, Any] = {"sample_runs": len(todo), "jobs": jobs,
                           "load_avg_1min_before": round(os.getloadavg()[0], 2),
                           "cpu_count": os.cpu_count()}
    local_rows, local_wall = _fly(LocalEngine(jobs), todo)
    wall_per_run = sum(r["wall_s"] for r in local_rows) / len(local_rows)
    per_run_s = sum(r["cpu_s"] for r in local_rows) / len(local_rows)
    out["local"] = {"wall_s": round(local_wall, 2),
                    "runs_per_min": round(60.0 * len(todo) / local_wall, 2),
                    "mean_run_wall_s": round(wall_per_run, 2),
                    "mean_run_cpu_s": round(per_run_s, 2),
                    "errors": sum(r["outcome"] == "error" for r in local_rows)}
    overhead_ms = 0.0
    if use_ray and importlib.util.find_spec("ray") is not None:
        import ray

        engine = RayEngine(jobs)
        t0 = time.perf_counter()
        try:
            engine.start()
        except EngineError as exc:
            out["ray"] = {"error": str(exc)}
        else:
            start_s = time.perf_counter() - t0
            try:
                ray_rows, ray_wall = _fly(engine, todo)
                over = ray_overhead(noop, jobs)
            finally:
                ray.shutdown()
            key = lambda r: r["run_id"]  # noqa: E731
            same = ([comparable(r) for r in sorted(local_rows, key=key)] ==
                    [comparable(r) for r in sorted(ray_rows, key=key)])
            overhead_ms = over["overhead_per_task_ms"]
            out["ray"] = {"startup_s": round(start_s, 2), "wall_s": round(ray_wall, 2),
                          "runs_per_min": round(60.0 * len(todo) / ray_wall, 2),
                          "rows_identical_to_local": same, **over}
    else:
        out["ray"] = {"error": "not measured (--no-ray or Ray not installed)"}
    proj_s = fine.n_runs * (per_run_s + overhead_ms / 1000.0) / cores
    out["projection"] = {"sweep": "gust-envelope --fine", "runs": fine.n_runs, "cores": cores,
                         "per_run_cpu_s": round(per_run_s, 2),
                         "per_run_wall_s_here": round(wall_per_run, 2),
                         "wall_s": round(proj_s, 1),
                         "wall_min": round(proj_s / 60.0, 1),
                         "one_core_h": round(fine.n_runs * per_run_s / 3600.0, 2)}
    out["load_avg_1min_after"] = round(os.getloadavg()[0], 2)
    return out


def main(argv: list[str] | None = None) -> int:
    """CLI entry point."""
    p = argparse.ArgumentParser(prog="python -m bench.sweep_bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--runs", type=int, default=6, help="sample runs per engine (default 6)")
    p.add_argument("--jobs", type=int, default=2, help="workers / Ray CPUs (default 2)")
    p.add_argument("--cores", type=int, default=100, help="cluster size to project to")
    p.add_argument("--noop", type=int, default=200, help="no-op tasks for Ray's overhead")
    p.add_argument("--no-ray", action="store_true", help="local engine only")
    args = p.parse_args(argv)
    if min(args.runs, args.jobs, args.cores, args.noop) < 1:
        p.error("--runs, --jobs, --cores and --noop must be >= 1")
    res = run(args.runs, args.jobs, args.cores, args.noop, not args.no_ray)
    if args.json:
        from gcs.cli.output import emit_json

        emit_json(res)
        return 0
    w = sys.stdout.write
    lo, ry, pr = res["local"], res["ray"], res["projection"]
    w(f"local ({args.jobs} workers): {lo['runs_per_min']} runs/min, {lo['mean_run_wall_s']} s "
      f"wall, {lo['mean_run_cpu_s']} s CPU per run (load {res['load_avg_1min_before']})\n")
    if "error" in ry:
        w(f"ray: {ry['error']}\n")
    else:
        w(f"ray ({args.jobs} CPUs): {ry['runs_per_min']} runs/min, start-up {ry['startup_s']} "
          f"s, overhead {ry['overhead_per_task_ms']} ms/task, rows identical: "
          f"{ry['rows_identical_to_local']}\n")
    w(f"projection: {pr['runs']} runs of {pr['sweep']} on {pr['cores']} cores: "
      f"{pr['wall_min']} min ({pr['one_core_h']} h on one core)\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
