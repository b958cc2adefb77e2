"""`gcs scenario sweep`: one scenario flown over a grid of changes (docs/sweeps.md).

Modules: model (the ``streamline.sweep/1`` file), docpath (paths into a scenario document),
spec (loading with located errors -> Sweep), cells (cells, their scenarios, seeds and runs),
worker (one run -> one row), engines (local process pool, Ray), rows (the JSON-lines rows
file, resume), runner (plan, skip finished, fly, write), tables (per-controller CSV and
aggregates), envelope (heatmaps, boundaries, worst cases, the report).
"""

from gcs.scenario.sweep.spec import Sweep, SweepError, load_sweep, sweep_from_dict

__all__ = ["Sweep", "SweepError", "load_sweep", "sweep_from_dict"]
