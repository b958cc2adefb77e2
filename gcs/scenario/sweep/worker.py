"""Flying one run of a sweep: a :class:`RunSpec` in, one result row (a plain dict) out.

``fly_run`` is what every engine calls, in this process, a pool worker or a Ray task. It
builds the cell's scenario, flies it with ``gcs.scenario.run.run_scenario`` (no outputs
written) and returns the row: the run's identity, parameters and seed, the chosen metrics,
the outcome (``collision``, ``safe`` or ``error``), the error text, the wall time and the CPU
time of this process [s] and the software version. A run that cannot be flown, or raises,
is an ``error`` row, never an exception: one bad cell does not stop a sweep of thousands.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

from gcs.scenario.sweep.cells import RunSpec

ROW_FIELDS = ("run_id", "cell", "params", "controller", "transport", "repeat", "seed",
              "outcome", "error", "metrics", "wall_s", "cpu_s", "version")
# Fields that depend on the machine, not on the run (left out when rows are compared).
VOLATILE_FIELDS = ("wall_s", "cpu_s", "version")


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, float):
        return round(value, 6)
    return value


def fly_run(run: RunSpec) -> dict[str, Any]:
    """Fly one run and return its row (see the module docstring)."""
    from gcs.scenario.loader import scenario_from_dict
    from gcs.scenario.run import run_scenario

    logging.getLogger("gcs").setLevel(logging.WARNING)
    t0, c0 = time.perf_counter(), time.process_time()
    metrics: dict[str, Any] = {}
    error: str | None = None
    try:
        sc = scenario_from_dict(run.scenario_doc, run.base_dir)
        result = run_scenario(sc, run.controller, run.transport, run.seed, out_dir=None,
                              plots=False)
        error = result.error
        metrics = {m: _clean(result.metrics.get(m)) for m in run.metrics}
        if "collision" not in metrics:
            metrics["collision"] = bool(result.metrics.get("collision"))
    except Exception as exc:  # a sweep records a broken run and goes on
        error = f"{type(exc).__name__}: {exc}"
    outcome = "error" if error else ("collision" if metrics.get("collision") else "safe")
    return {"run_id": run.run_id, "cell": run.cell, "params": run.params,
            "controller": run.controller, "transport": run.transport, "repeat": run.repeat,
            "seed": run.seed, "outcome": outcome, "error": error, "metrics": metrics,
            "wall_s": round(time.perf_counter() - t0, 3),
            "cpu_s": round(time.process_time() - c0, 3), "version": run.version}


def comparable(row: dict[str, Any]) -> dict[str, Any]:
    """The row without its machine-dependent fields (wall time, version)."""
    return {k: v for k, v in row.items() if k not in VOLATILE_FIELDS}
