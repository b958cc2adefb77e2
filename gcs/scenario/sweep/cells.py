"""A sweep's cells and runs: parameter points, their scenario documents and their seeds.

A **cell** is one point of the axes' product (index in row-major order of the axes as
written, and its parameter values). A **run** is one (cell, controller, transport, repeat);
its seed is drawn from ``(sweep seed, cell key, repeat)`` with SHA-256, so it does not depend
on the order or the machine the runs are flown on, and ``run_id`` (from the same inputs and
the controller and transport) names it in the rows file for --resume. All controllers of a
cell and repeat fly the same seed (common random numbers).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from gcs.scenario.sweep import docpath
from gcs.scenario.sweep.model import Derived
from gcs.scenario.sweep.spec import Sweep


@dataclass(frozen=True)
class Cell:
    """One parameter point: ``index`` in the grid and the axis values by name."""

    index: int
    params: dict[str, Any]

    @property
    def key(self) -> str:
        """Canonical JSON of the parameters (what seeds and run ids are made from)."""
        return json.dumps(self.params, sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class RunSpec:
    """One run to fly: what a worker needs, all plain data (picklable, JSON-able)."""

    run_id: str
    cell: int
    params: dict[str, Any]
    controller: str
    transport: str
    repeat: int
    seed: int
    scenario_doc: dict[str, Any]
    base_dir: str
    metrics: tuple[str, ...]
    version: str


def cells(sweep: Sweep) -> Iterator[Cell]:
    """The sweep's cells in row-major order of its axes."""
    names = [a.name for a in sweep.axes]
    for i, values in enumerate(itertools.product(*(a.values for a in sweep.axes))):
        yield Cell(i, dict(zip(names, values, strict=True)))


def _value(op: Any, params: dict[str, Any]) -> float:
    return float(params[op]) if isinstance(op, str) else float(op)


def derive(d: Derived, params: dict[str, Any]) -> Any:
    """A derived value: a wind vector [n, e, 0] m/s NED, or a sum."""
    if d.wind_vector is not None:
        speed = _value(d.wind_vector.speed, params)
        a = math.radians(_value(d.wind_vector.towards_deg, params))
        return [round(speed * math.cos(a), 6), round(speed * math.sin(a), 6), 0.0]
    return round(sum(_value(op, params) for op in d.sum or ()), 9)


def cell_scenario(sweep: Sweep, cell: Cell) -> dict[str, Any]:
    """The cell's scenario document: the base with ``set``, the axes and derived values
    written in, its own name, no expectations (a sweep measures; it does not judge), no GIF.
    """
    doc = copy.deepcopy(sweep.base_doc)
    for path, value in sweep.fixed:
        docpath.put(doc, path, copy.deepcopy(value))
    for axis in sweep.axes:
        if axis.path is not None:
            docpath.put(doc, axis.path, cell.params[axis.name])
    for d in sweep.derived:
        docpath.put(doc, d.path, derive(d, cell.params))
    doc["name"] = f"{sweep.name}-c{cell.index:05d}"
    doc["title"] = f"{sweep.title}: " + ", ".join(f"{k} {v}" for k, v in cell.params.items())
    doc["expect"] = {}
    doc["controllers"] = {c: {} for c in doc.get("controllers", {})}
    doc["transports"] = sorted(set(doc.get("transports", ["inprocess"])) |
                               set(sweep.transports))
    doc["plots"] = {"gif": False}
    return doc


def _digest(*parts: Any) -> bytes:
    return hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()


def run_seed(sweep_seed: int, cell: Cell, repeat: int) -> int:
    """The run's seed from (sweep seed, cell, repeat): 31 bits, machine independent."""
    return int.from_bytes(_digest("seed", sweep_seed, cell.key, repeat)[:4], "big") & 0x7FFFFFFF


def runs(sweep: Sweep, version: str = "") -> Iterator[RunSpec]:
    """Every run of the sweep, cell by cell (controllers, transports, repeats inside)."""
    for cell in cells(sweep):
        doc = cell_scenario(sweep, cell)
        for rep in range(sweep.repeats):
            seed = run_seed(sweep.seed, cell, rep)
            for ctl in sweep.controllers:
                for tr in sweep.transports:
                    rid = _digest("run", sweep.seed, cell.key, rep, ctl, tr).hex()[:16]
                    yield RunSpec(rid, cell.index, cell.params, ctl, tr, rep, seed, doc,
                                  sweep.base_dir, sweep.metrics, version)


def check_cells(sweep: Sweep, limit: int = 5) -> list[tuple[str, str]]:
    """Validate every distinct cell scenario; up to ``limit`` (where, message) problems."""
    from gcs.scenario.loader import ScenarioError, scenario_from_dict

    out: list[tuple[str, str]] = []
    for cell in cells(sweep):
        try:
            scenario_from_dict(cell_scenario(sweep, cell), sweep.base_dir)
        except ScenarioError as exc:
            for p in exc.problems:
                out.append((f"cell {cell.index} {cell.key}", str(p)))
        except docpath.PathError as exc:
            out.append((f"cell {cell.index} {cell.key}", str(exc)))
        if len(out) >= limit:
            break
    return out[:limit]
