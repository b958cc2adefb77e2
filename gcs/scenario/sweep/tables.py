"""Rows -> tables: one CSV per controller, aggregates per controller and per envelope cell.

``write_tables(sweep, rows, out)`` writes ``<out>/table-<controller>.csv`` (one line per
run, sorted by cell, repeat and transport: the parameters, seed, outcome, metrics, error,
wall time [s], version). ``controller_summary`` and ``grid`` aggregate the rows that flew
(error rows are counted apart): collision rate = collisions / runs flown; min clearance = the
smallest ``min_clearance_m`` (m; negative = penetration depth of the collision sphere).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from gcs.scenario.sweep.spec import Sweep


def _sorted(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted(rows, key=lambda r: (r["cell"], r["repeat"], r["transport"]))


def write_tables(sweep: Sweep, rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """One CSV per controller; returns the files written."""
    names = [a.name for a in sweep.axes]
    files = []
    for ctl in sweep.controllers:
        mine = _sorted([r for r in rows if r["controller"] == ctl])
        path = out / f"table-{ctl}.csv"
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["run_id", "cell", *names, "repeat", "transport", "seed", "outcome",
                        *sweep.metrics, "error", "wall_s", "cpu_s", "version"])
            for r in mine:
                w.writerow([r["run_id"], r["cell"], *(r["params"].get(n) for n in names),
                            r["repeat"], r["transport"], r["seed"], r["outcome"],
                            *(_csv(r["metrics"].get(m)) for m in sweep.metrics),
                            r["error"] or "", r["wall_s"], _csv(r.get("cpu_s")),
                            r["version"]])
        files.append(path)
    return files


def _csv(v: Any) -> Any:
    return "" if v is None else v


def _flown(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r["outcome"] != "error"]


def _min_clearance(rows: list[dict[str, Any]]) -> float | None:
    vals = [r["metrics"].get("min_clearance_m") for r in rows]
    vals = [v for v in vals if v is not None]
    return round(min(vals), 4) if vals else None


def controller_summary(sweep: Sweep, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per controller: runs, errors, collisions, collision rate, worst clearance [m]."""
    out = {}
    for ctl in sweep.controllers:
        mine = [r for r in rows if r["controller"] == ctl]
        flown = _flown(mine)
        hits = sum(1 for r in flown if r["outcome"] == "collision")
        out[ctl] = {"runs": len(flown), "errors": len(mine) - len(flown), "collisions": hits,
                    "collision_rate": round(hits / len(flown), 4) if flown else None,
                    "min_clearance_m": _min_clearance(flown),
                    "max_deviation_m": _largest(flown, "max_deviation_m")}
        if "reconverge_s" in sweep.metrics:
            safe = [r for r in flown if r["outcome"] == "safe"]
            out[ctl]["reconverge_s_max"] = _largest(safe, "reconverge_s")
            out[ctl]["not_reconverged"] = sum(
                1 for r in safe if r["metrics"].get("reconverge_s") is None)
    return out


def _largest(rows: list[dict[str, Any]], metric: str) -> float | None:
    vals = [r["metrics"].get(metric) for r in rows]
    vals = [v for v in vals if v is not None]
    return round(max(vals), 4) if vals else None


def grid(sweep: Sweep, rows: list[dict[str, Any]], controller: str,
         facet_value: Any = None) -> dict[str, Any]:
    """Collision rate and min clearance over the envelope's (y, x) values for one
    controller (and facet value): arrays of shape (len(y values), len(x values)), NaN where
    nothing flew; other axes and repeats are pooled."""
    env = sweep.envelope
    xs = next(a.values for a in sweep.axes if a.name == env.x)
    ys = next(a.values for a in sweep.axes if a.name == env.y)
    rate = np.full((len(ys), len(xs)), math.nan)
    clear = np.full((len(ys), len(xs)), math.nan)
    count = np.zeros((len(ys), len(xs)), dtype=int)
    mine = [r for r in _flown(rows) if r["controller"] == controller and
            (env.facet is None or r["params"].get(env.facet) == facet_value)]
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            here = [r for r in mine if r["params"].get(env.x) == x and r["params"].get(env.y) == y]
            if not here:
                continue
            count[i, j] = len(here)
            rate[i, j] = sum(r["outcome"] == "collision" for r in here) / len(here)
            c = _min_clearance(here)
            clear[i, j] = math.nan if c is None else c
    return {"x": list(xs), "y": list(ys), "collision_rate": rate, "min_clearance_m": clear,
            "runs": count}


def boundary(g: dict[str, Any]) -> list[dict[str, Any]]:
    """For each x value: the y values at which this controller collided (first, last and
    all, in axis order), or none."""
    out = []
    for j, x in enumerate(g["x"]):
        hit = [g["y"][i] for i in range(len(g["y"])) if g["collision_rate"][i, j] > 0]
        out.append({"x": x, "collides_at_y": hit, "first_y": hit[0] if hit else None})
    return out
