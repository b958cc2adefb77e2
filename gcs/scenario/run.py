"""Run scenarios: one (scenario, controller, transport, seed) at a time, with outputs.

``run_scenario`` flies the run (see gcs.scenario.runner_flight, .sim_adapter, .mavlink),
computes the metrics, checks the expectations and, with ``out_dir``, writes
``<out_dir>/<scenario>/<controller>[-mavlink]/``: ``metrics.json`` (metrics, checks, pass),
``trace.csv``, ``top.png``, ``timeseries.png`` and, for scenarios with ``plots.gif``,
``top.gif``. A run that cannot be carried out (the vehicle never reached the path start,
the simulator died) is a failed result with ``error`` set, not an exception.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airframe.spec import load_vehicle_spec
from gcs.mission.geometry import compile_path
from gcs.scenario.metrics import Check, RunContext, check_expectations, compute_metrics
from gcs.scenario.model import Scenario
from gcs.scenario.runner_flight import ScenarioRunError
from gcs.scenario.trace import Trace

# a SimCore physics factory (spec, physics_hz) -> plant, e.g. sim_bridge.sih_plant's; typed
# loosely here: the scenario runner reaches the simulator only through its in-process drivers
PlantFactory = Callable[[Any, float], Any]

log = logging.getLogger(__name__)

ProgressFn = Callable[[float, str], None]


@dataclass
class RunResult:
    """Outcome of one run: metrics, the expectation checks, output files, wall time [s]."""

    scenario: str
    controller: str
    transport: str
    seed: int
    metrics: dict[str, Any]
    checks: list[Check]
    passed: bool
    wall_s: float
    error: str | None = None
    files: dict[str, str] = field(default_factory=dict)
    trace: Trace | None = field(default=None, repr=False)

    @property
    def key(self) -> str:
        """Output folder name: the controller, with '-mavlink' over MAVLink."""
        return self.controller + ("-mavlink" if self.transport == "mavlink" else "")

    def to_dict(self) -> dict[str, Any]:
        """JSON form (no time series)."""
        return {"scenario": self.scenario, "controller": self.controller,
                "transport": self.transport, "seed": self.seed, "passed": self.passed,
                "error": self.error, "metrics": self.metrics,
                "checks": [c.to_dict() for c in self.checks], "files": self.files,
                "wall_s": round(self.wall_s, 3)}


def run_context(scenario: Scenario) -> RunContext:
    """What the metrics need about a scenario (path, obstacles, vehicle size, windows)."""
    from gcs.scenario.sim_adapter import disturbance_window

    return RunContext(
        path=compile_path(scenario.mission),
        obstacles=tuple(scenario.world.obstacles),
        vehicle_radius_m=load_vehicle_spec(scenario.vehicle).radius_m,
        disturbance_s=disturbance_window(scenario),
        threshold_m=scenario.reconverge_threshold_m,
        settle_s=scenario.settle_s,
        geofence=scenario.mission.geofence,
    )


def fly(scenario: Scenario, controller: str, transport: str, seed: int,
        progress: ProgressFn | None = None, plant: PlantFactory | None = None) -> Trace:
    """Fly one run and return its trace (ScenarioRunError if it cannot be flown).

    `plant`: in-process only, the physics instead of the vehicle's JSBSim model (PX4's SIH
    equations: sim_bridge.sih_plant.sih_plant_factory)."""
    if controller not in scenario.controllers:
        raise ScenarioRunError(f"scenario {scenario.name!r} does not list controller "
                               f"{controller!r} (it lists {', '.join(scenario.controllers)})")
    if transport not in scenario.transports:
        raise ScenarioRunError(f"scenario {scenario.name!r} does not list transport "
                               f"{transport!r} (it lists {', '.join(scenario.transports)})")
    if transport == "mavlink":
        if plant is not None:
            raise ScenarioRunError("another plant than the JSBSim airframe is in-process only")
        if controller == "geometric":
            raise ScenarioRunError("the geometric controller sends thrust and moments straight "
                                   "to the mixer: in-process only (MAVLink carries velocity, "
                                   "position and rate setpoints)")
        from gcs.scenario.mavlink import fly_mavlink

        return asyncio.run(fly_mavlink(scenario, controller, seed, progress))
    if controller == "geometric":
        from gcs.scenario.sim_adapter import fly_geometric

        return fly_geometric(scenario, seed, progress, plant)
    return asyncio.run(_fly_inprocess(scenario, controller, seed, progress, plant))


async def _fly_inprocess(scenario: Scenario, controller: str, seed: int,
                         progress: ProgressFn | None, plant: PlantFactory | None) -> Trace:
    from gcs.offboard.sim_vehicle import SimVehicle
    from gcs.scenario.runner_flight import fly_with_runner
    from gcs.scenario.sim_adapter import SimHooks

    vehicle = SimVehicle(vehicle=scenario.vehicle, world=scenario.world, seed=seed,
                         plant=plant)
    try:
        return await fly_with_runner(scenario, controller, vehicle, SimHooks(vehicle),
                                     progress=progress)
    finally:
        await vehicle.close()


def run_scenario(scenario: Scenario, controller: str, transport: str = "inprocess",
                 seed: int | None = None, out_dir: str | Path | None = None,
                 plots: bool = True, progress: ProgressFn | None = None,
                 plant: PlantFactory | None = None) -> RunResult:
    """Fly, measure, check and (with ``out_dir``) write one run's outputs (`plant`: see
    `fly`)."""
    seed = scenario.seed if seed is None else int(seed)
    wall0 = time.perf_counter()
    try:
        trace = fly(scenario, controller, transport, seed, progress, plant)
    except ScenarioRunError as exc:
        return RunResult(scenario.name, controller, transport, seed, {}, [], False,
                         time.perf_counter() - wall0, error=str(exc))
    result = evaluate(scenario, controller, transport, seed, trace, out_dir, plots)
    result.wall_s = time.perf_counter() - wall0
    return result


def evaluate(scenario: Scenario, controller: str, transport: str, seed: int, trace: Trace,
             out_dir: str | Path | None = None, plots: bool = True) -> RunResult:
    """Metrics and expectation checks of a flown trace (and its outputs with ``out_dir``)."""
    wall0 = time.perf_counter()
    ctx = run_context(scenario)
    metrics = compute_metrics(trace, ctx)
    checks = check_expectations(scenario.expectations.get(controller, ()), metrics)
    result = RunResult(scenario.name, controller, transport, seed, metrics, checks,
                       all(c.passed for c in checks), time.perf_counter() - wall0,
                       trace=trace)
    if out_dir is not None:
        write_outputs(result, scenario, ctx, Path(out_dir), plots)
    return result


def write_outputs(result: RunResult, scenario: Scenario, ctx: RunContext, out_dir: Path,
                  plots: bool = True) -> Path:
    """Write metrics.json, trace.csv and the figures of a run; returns its folder."""
    from gcs.scenario.sim_adapter import disturbance_labels

    folder = out_dir / scenario.name / result.key
    folder.mkdir(parents=True, exist_ok=True)
    trace = result.trace
    assert trace is not None
    trace.write_csv(folder / "trace.csv")
    result.files["trace"] = str(folder / "trace.csv")
    if plots and len(trace):
        from gcs.scenario import plots as fig

        speed_panel = any(e.action in ("set_speed", "reverse") for e in scenario.schedule)
        result.files["top"] = str(fig.top_view(
            folder / "top.png", scenario.title, result.controller, ctx.path, ctx.obstacles,
            trace, result.metrics, disturbance_labels(scenario), fence=ctx.geofence))
        result.files["timeseries"] = str(fig.time_series(
            folder / "timeseries.png", scenario.title, result.controller, ctx.path, trace,
            result.metrics, ctx.threshold_m, speed_panel, fence=ctx.geofence))
        if scenario.gif:
            t_from = trace.released_s if trace.released_s is not None else float(trace.t_s[0])
            result.files["gif"] = str(fig.top_view_gif(
                folder / "top.gif", scenario.title, result.controller, ctx.path,
                ctx.obstacles, trace, t_from - 1.0))
    result.files["metrics"] = str(folder / "metrics.json")
    (folder / "metrics.json").write_text(json.dumps(result.to_dict(), indent=2,
                                                    allow_nan=False) + "\n")
    return folder
