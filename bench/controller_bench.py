"""Geometric velocity controller (thesis eq. 3.5): step cost and the thesis circle.

1. Step cost: the controller on a slowly varying state; median and 90th-percentile step
   time [us] over batches, next to a baseline measured in the same run (one 3x3 matrix-vector
   product and a cross product in numpy) so the ratio is comparable across machines.
2. Thesis circle (examples/thesis-circle.json, two turns of r = 2 m) in the in-process
   simulator at each speed, on each vehicle with its Table 4.1 preset: cross-track RMS and
   max against truth [cm] for the PX4-like velocity cascade ("velocity"), the geometric
   controller's (f, M) straight into the mixer ("geometric") and its body rates + thrust into
   the PX4-like rate loop ("attitude-rate", in-process) and the same body rates + thrust as
   SET_ATTITUDE_TARGET through MAVSDK at 100 Hz to the MAVLink simulator subprocess at 2x
   real time, flown by the mission runner ("attitude_rate_mavlink"; its figures include the
   runner's takeoff/transit/landing phases as the runner reports them, truth).

    python -m bench.controller_bench [--json] [--steps N] [--preset NAME] [--no-circle]
        [--no-mavlink] [--speeds 0.2,0.5,1,2] [--vehicles typhoon_h480,custom_hexa]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from contract.so3 import exp_so3
from gcs.offboard.controllers.gains import preset_gains
from gcs.offboard.controllers.geometric import GeometricVelocityController
from gcs.offboard.controllers.thrust_model import ThrustModel

# Inertial data of the two Table 4.1 vehicles (Typhoon: Gazebo model, thesis mass; custom
# hexa: thesis mass, inertia of a 1.4 kg hexa). Only the cost is measured here.
_BODIES = {
    "typhoon_h480": (2.25, np.diag([0.011, 0.015, 0.021])),
    "custom_hexa": (1.39, np.diag([0.0093, 0.0093, 0.0168])),
}


class _Body:
    def __init__(self, mass_kg: float, inertia_kg_m2: np.ndarray) -> None:
        self.mass_kg = mass_kg
        self.inertia_kg_m2 = inertia_kg_m2


def _time_batches(fn, steps: int, batch: int) -> list[float]:
    per_step_us = []
    for start in range(0, steps, batch):
        n = min(batch, steps - start)
        t0 = time.perf_counter()
        for k in range(start, start + n):
            fn(k)
        per_step_us.append((time.perf_counter() - t0) / n * 1e6)
    return per_step_us


CIRCLE_MISSION = Path(__file__).resolve().parent.parent / "examples" / "thesis-circle.json"
CIRCLE_SPEEDS_M_S = (0.2, 0.5, 1.0, 2.0)
CIRCLE_CONTROLLERS = ("velocity", "geometric", "attitude-rate")


def circle_figures(
    speeds: tuple[float, ...] = CIRCLE_SPEEDS_M_S,
    vehicles: tuple[str, ...] = tuple(_BODIES),
    progress: bool = False,
) -> dict[str, Any]:
    """Cross-track RMS / max [cm] on the thesis circle per vehicle, controller and speed.

    Keys: circle_<vehicle>_<controller>_<speed>_{rms_cm,max_cm}; a flight that does not
    complete the mission reports its figures plus ..._completed = False.
    """
    from gcs.mission.io import load_mission
    from gcs.offboard.inprocess import fly_mission

    mission = load_mission(CIRCLE_MISSION)
    out: dict[str, Any] = {}
    for vehicle in vehicles:
        for controller in CIRCLE_CONTROLLERS:
            for speed in speeds:
                if progress:
                    sys.stderr.write(f"circle: {vehicle} {controller} {speed:g} m/s\n")
                r = fly_mission(mission, vehicle, controller, speed_m_s=speed)
                key = f"circle_{vehicle}_{controller.replace('-', '_')}_{speed:g}"
                out[f"{key}_rms_cm"] = round(100.0 * r.cross_track_rms_m, 2)
                out[f"{key}_max_cm"] = round(100.0 * r.cross_track_max_m, 2)
                if not r.completed:
                    out[f"{key}_completed"] = False
    return out


MAVLINK_SIM_SPEED = 2.0


async def _fly_over_mavlink(vehicle: str, speed_m_s: float) -> Any:
    import json
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from airframe.spec import load_vehicle_spec
    from gcs.mission.model import Mission
    from gcs.offboard.controllers.registry import ControllerOptions, controller_factory
    from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock
    from gcs.offboard.runner import MissionRunner, RunnerConfig
    from gcs.offboard.runner_config import timing_at_sim_speed
    from gcs.sim_launcher import SimProcess

    raw = json.loads(CIRCLE_MISSION.read_text())
    raw["defaults"]["speed"] = speed_m_s
    mission = Mission.model_validate(raw)
    k = MAVLINK_SIM_SPEED
    sim = SimProcess(speed=k, extra_args=("--vehicle", vehicle))
    sim.start()
    link = MavsdkVehicle(sim.url, clock=RealClock(speed=k), telemetry_rate_hz=100.0)
    config = RunnerConfig(
        rate_hz=100.0,
        controller=controller_factory(
            "attitude-rate", ControllerOptions(spec=load_vehicle_spec(vehicle))
        ),
        **timing_at_sim_speed(k, stall_s=1.0),
        connect_timeout_s=10.0,
    )
    try:
        return await MissionRunner(link, mission, config).run()
    finally:
        await link.close()
        sim.stop()


def mavlink_figures(
    speeds: tuple[float, ...] = CIRCLE_SPEEDS_M_S,
    vehicles: tuple[str, ...] = tuple(_BODIES),
    progress: bool = False,
) -> dict[str, Any]:
    """Truth cross-track RMS / max [cm] of the attitude-rate path over MAVLink (MAVSDK) on
    the thesis circle; keys circle_<vehicle>_attitude_rate_mavlink_<speed>_{rms,max}_cm,
    plus ..._outcome when the flight did not complete."""
    import asyncio

    out: dict[str, Any] = {}
    for vehicle in vehicles:
        for speed in speeds:
            if progress:
                sys.stderr.write(f"circle over MAVLink: {vehicle} {speed:g} m/s\n")
            summary = asyncio.run(_fly_over_mavlink(vehicle, speed))
            key = f"circle_{vehicle}_attitude_rate_mavlink_{speed:g}"
            rms, mx = summary.truth_cross_track_rms_m, summary.truth_cross_track_max_m
            out[f"{key}_rms_cm"] = None if rms is None else round(100.0 * rms, 2)
            out[f"{key}_max_cm"] = None if mx is None else round(100.0 * mx, 2)
            if summary.outcome != "completed":
                out[f"{key}_outcome"] = f"{summary.outcome}: {summary.reason}"
    return out


def run(
    steps: int = 20_000,
    preset: str = "typhoon_h480",
    batch: int = 200,
    circle: bool = True,
    mavlink: bool = True,
    speeds: tuple[float, ...] = CIRCLE_SPEEDS_M_S,
    vehicles: tuple[str, ...] = tuple(_BODIES),
    progress: bool = False,
) -> dict[str, Any]:
    """Time `steps` controller updates (medians [us], ratio to the baseline) and, with
    `circle`, fly the thesis circle in-process (circle_figures) and, with `mavlink`, over
    MAVLink (mavlink_figures)."""
    if steps < batch:
        raise ValueError(f"steps ({steps}) must be at least one batch ({batch})")
    mass, inertia = _BODIES[preset]
    ctrl = GeometricVelocityController(
        _Body(mass, inertia), preset_gains(preset), ThrustModel.from_hover(mass, 0.45)
    )
    dt = 0.01
    # Precompute a smooth state trajectory so the timing covers only the controller.
    n_states = 1000
    ts = np.arange(n_states) * dt
    rotations = [exp_so3(np.array([0.1 * math.sin(t), 0.1 * math.cos(t), 0.3 * t])) for t in ts]
    vels = [np.array([math.cos(t), math.sin(t), 0.05]) for t in ts]
    omegas = [np.array([0.1 * math.cos(t), -0.1 * math.sin(t), 0.3]) for t in ts]
    v_des = [np.array([math.cos(t + 0.1), math.sin(t + 0.1), 0.0]) for t in ts]
    a_ff = [np.array([-math.sin(t + 0.1), math.cos(t + 0.1), 0.0]) for t in ts]

    def step(k: int) -> None:
        i = k % n_states
        ctrl.update(dt, vels[i], rotations[i], omegas[i], v_des[i], a_ff[i], 0.3 * ts[i])

    a = np.random.default_rng(0).normal(size=(3, 3))
    x = np.ones(3)

    def baseline(_k: int) -> None:
        np.cross(a @ x, x)

    _time_batches(step, batch, batch)  # warm-up
    ctrl.reset()
    ctrl_us = _time_batches(step, steps, batch)
    base_us = _time_batches(baseline, steps, batch)
    median = statistics.median(ctrl_us)
    base = statistics.median(base_us)
    figures = {
        "benchmark": "controller_bench",
        "controller": "geometric_eq_3_5",
        "preset": preset,
        "steps": steps,
        "step_median_us": round(median, 2),
        "step_p90_us": round(float(np.percentile(ctrl_us, 90)), 2),
        "baseline_median_us": round(base, 3),
        "ratio_to_baseline": round(median / base, 1),
        "max_rate_hz_one_core": round(1e6 / median),
    }
    if circle:
        figures.update(circle_figures(speeds, vehicles, progress))
    if circle and mavlink:
        figures.update(mavlink_figures(speeds, vehicles, progress))
    return figures


def main(argv: list[str] | None = None) -> int:
    """CLI entry: prints a short summary, or one JSON object with --json."""
    parser = argparse.ArgumentParser(prog="python -m bench.controller_bench", description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--preset", choices=sorted(_BODIES), default="typhoon_h480")
    parser.add_argument("--no-circle", action="store_true", help="step cost only")
    parser.add_argument(
        "--no-mavlink", action="store_true", help="leave out the flights over MAVLink"
    )
    parser.add_argument(
        "--speeds",
        default=",".join(f"{v:g}" for v in CIRCLE_SPEEDS_M_S),
        help="circle speeds [m/s], comma-separated",
    )
    parser.add_argument("--vehicles", default=",".join(_BODIES), help="vehicles, comma-separated")
    args = parser.parse_args(argv)
    try:
        speeds = tuple(float(v) for v in args.speeds.split(","))
    except ValueError:
        parser.error(f"--speeds: expected comma-separated numbers, got {args.speeds!r}")
    vehicles = tuple(v for v in args.vehicles.split(",") if v)
    unknown = [v for v in vehicles if v not in _BODIES]
    if unknown:
        parser.error(f"--vehicles: unknown {', '.join(unknown)}; known: {', '.join(_BODIES)}")
    result = run(
        steps=args.steps,
        preset=args.preset,
        circle=not args.no_circle,
        speeds=speeds,
        vehicles=vehicles,
        progress=not args.json,
    )
    if args.json:
        from gcs.cli.output import emit_json

        emit_json(result)
    else:
        sys.stdout.write(
            f"geometric controller ({result['preset']}): median {result['step_median_us']} us/step"
            f" (p90 {result['step_p90_us']} us), {result['ratio_to_baseline']}x a numpy 3x3"
            f" matvec+cross ({result['baseline_median_us']} us)\n"
        )
        for key, value in result.items():
            if key.startswith("circle_"):
                sys.stdout.write(f"  {key:48s} {value}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
