"""Robustness of the wind-gust claim: collision rate per controller over gust strength x duration.

The wind-gust-circle scenario (Typhoon H480, circle r = 2 m around a 0.6 m pillar at 0.5 m/s)
with its wind replaced by a step gust towards the south-west of each strength [m/s] and
duration [s], switched on at the scenario's time (16 s, vehicle on the south-west side);
each run lasts until 25 s after the gust ends (end_s = 41 s + duration). Every (strength,
duration) cell is flown in-process with every controller; reported: the collision rate per
controller, and per cell whether it collided, the minimum clearance and the maximum deviation
from the path.

A thin client of the sweep engine (gcs.scenario.sweep, docs/sweeps.md): the grid is a
``streamline.sweep/1`` document built here and flown by the local engine; each run's seed
comes from (``--seed``, cell, repeat) like every sweep's. The general tool, with resume,
tables, heatmaps and Ray, is ``gcs scenario sweep`` (sweeps/gust-envelope.json).

    python -m bench.scenario_sweep_bench [--json] [--strengths 3,5,7,9,11]
        [--durations 4,7,10,13,16] [--controllers velocity,geometric,trajectory] [--jobs 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

SCENARIO = "wind-gust-circle"
STRENGTHS_M_S = (3.0, 5.0, 7.0, 9.0, 11.0)
DURATIONS_S = (4.0, 7.0, 10.0, 13.0, 16.0)
CONTROLLERS = ("velocity", "geometric", "trajectory")
DIRECTION_DEG = 225.0  # the air moves towards the south-west (outwards on that side)
SETTLE_AFTER_S = 25.0
GUST_ON_S = 16.0  # the scenario's own onset


def sweep_doc(strengths: tuple[float, ...], durations: tuple[float, ...],
              controllers: tuple[str, ...], seed: int = 0) -> dict[str, Any]:
    """The bench's grid as a streamline.sweep/1 document."""
    return {"schema": "streamline.sweep/1", "name": "gust-bench", "scenario": SCENARIO,
            "seed": seed,
            "axes": [{"name": "strength_m_s", "list": list(strengths)},
                     {"name": "duration_s", "list": list(durations)},
                     {"name": "direction_deg", "list": [DIRECTION_DEG]}],
            "derived": [{"path": "world.wind[0].steps[0].vel_ned_m_s",
                         "wind_vector": {"speed": "strength_m_s",
                                         "towards_deg": "direction_deg"}},
                        {"path": "world.wind[0].steps[1].t_s", "sum": [GUST_ON_S, "duration_s"]},
                        {"path": "end_s", "sum": [GUST_ON_S + SETTLE_AFTER_S, "duration_s"]}],
            "controllers": list(controllers),
            "metrics": ["collision", "min_clearance_m", "max_deviation_m", "reconverge_s"]}


def _cell_row(row: dict[str, Any]) -> dict[str, Any]:
    m = row["metrics"]
    return {"strength_m_s": row["params"]["strength_m_s"],
            "duration_s": row["params"]["duration_s"], "controller": row["controller"],
            "error": row["error"], "collision": m.get("collision"),
            "min_clearance_m": m.get("min_clearance_m"),
            "max_deviation_m": m.get("max_deviation_m"), "reconverge_s": m.get("reconverge_s"),
            "seed": row["seed"], "wall_s": round(row["wall_s"], 2)}


def run(strengths: tuple[float, ...] = STRENGTHS_M_S, durations: tuple[float, ...] = DURATIONS_S,
        controllers: tuple[str, ...] = CONTROLLERS, jobs: int = 2, seed: int = 0,
        progress: bool = True) -> dict[str, Any]:
    """Fly the sweep; returns the collision rate per controller and every cell's figures."""
    from gcs.scenario.sweep import sweep_from_dict
    from gcs.scenario.sweep.cells import runs
    from gcs.scenario.sweep.engines import LocalEngine

    sweep = sweep_from_dict(sweep_doc(strengths, durations, controllers, seed))
    todo = list(runs(sweep))
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []

    def note(raw: dict[str, Any]) -> None:
        row = _cell_row(raw)
        rows.append(row)
        if progress:
            what = "ERROR" if row["error"] else ("COLLISION" if row["collision"] else "safe")
            sys.stderr.write(f"\r[{len(rows)}/{len(todo)}] {row['controller']:10s} "
                             f"{row['strength_m_s']:4.1f} m/s {row['duration_s']:4.1f} s: "
                             f"{what}\x1b[K")
            sys.stderr.flush()

    LocalEngine(jobs).run(todo, note)
    if progress:
        sys.stderr.write("\n")
    key = {c: i for i, c in enumerate(controllers)}
    rows.sort(key=lambda r: (key[r["controller"]], r["strength_m_s"], r["duration_s"]))
    out: dict[str, Any] = {"scenario": SCENARIO, "direction_deg": DIRECTION_DEG,
                           "strengths_m_s": list(strengths), "durations_s": list(durations),
                           "runs": len(rows), "wall_s": round(time.perf_counter() - t0, 1)}
    for c in controllers:
        mine = [r for r in rows if r["controller"] == c and not r["error"]]
        out[f"collision_rate_{c}"] = round(sum(bool(r["collision"]) for r in mine) /
                                           max(len(mine), 1), 3)
        out[f"grid_{c}"] = [
            "".join("X" if _cell(rows, c, s, d)["collision"] else "." for d in durations)
            for s in strengths]
    out["errors"] = sum(1 for r in rows if r["error"])
    out["cells"] = rows
    return out


def _cell(rows: list[dict[str, Any]], c: str, s: float, d: float) -> dict[str, Any]:
    return next(r for r in rows if r["controller"] == c and r["strength_m_s"] == s
                and r["duration_s"] == d)


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(x) for x in text.split(","))


def main(argv: list[str] | None = None) -> int:
    """CLI entry point."""
    p = argparse.ArgumentParser(prog="python -m bench.scenario_sweep_bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--strengths", type=_floats, default=STRENGTHS_M_S, metavar="LIST")
    p.add_argument("--durations", type=_floats, default=DURATIONS_S, metavar="LIST")
    p.add_argument("--controllers", type=lambda t: tuple(t.split(",")), default=CONTROLLERS)
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    bad = [c for c in args.controllers if c not in CONTROLLERS]
    if bad:
        p.error(f"unknown controller(s) {bad}; known: {', '.join(CONTROLLERS)}")
    res = run(args.strengths, args.durations, args.controllers, args.jobs, args.seed)
    if args.json:
        from gcs.cli.output import emit_json

        emit_json(res)
        return 0
    out = sys.stdout
    out.write(f"{SCENARIO}: step gust towards {DIRECTION_DEG:g} deg, {res['runs']} runs in "
              f"{res['wall_s']} s\n")
    head = "strength \\ duration " + " ".join(f"{d:>4g}s" for d in res["durations_s"])
    for c in args.controllers:
        out.write(f"\n{c}: collision rate {100 * res[f'collision_rate_{c}']:.0f} %\n{head}\n")
        for s, line in zip(res["strengths_m_s"], res[f"grid_{c}"], strict=True):
            out.write(f"{s:>14g} m/s  " + " ".join(f"{ch:>5s}" for ch in line) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
