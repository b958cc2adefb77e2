"""Our airframe against PX4's SIH equations, the same PX4 cascade flying both.

    python -m bench.sih_reference_bench [--json]

No PX4 SITL runs here, so where a figure cannot be reached with PX4's gains, the reference is
PX4's own simulator equations (`sim_bridge.sih_plant`: SIH's rigid body, first-order motors and
linear drag, with the vehicle's mass, inertia, rotors and motor time constants, KDV the
airframe's drag at the wind speed of the run). Two flights, each on the JSBSim airframe
(Gazebo's rotor drag per rotor speed, body drag, axial thrust loss) and on SIH's equations:

- **wind-step hold** (issue 3 / 14): hold (0, 0, -2) m, a 3 m/s wind from the south (air
  moving north) from t = 8 s, 30 s sampled every 10 ms: peak distance from the hold point,
  horizontal and vertical parts, custom_hexa and typhoon_h480;
- **gust circle** (`wind-gust-circle`, in-process): the velocity controller pushed off, back
  within 0.1 m after, altitude error, clearance; trajectory tracking's collision with the
  pillar; SIH's KDV at the gust's 7 m/s.

Figures per flight: `peak_m`, `peak_horizontal_m`, `peak_vertical_m` (wind step);
`max_deviation_m`, `reconverge_s`, `max_altitude_error_m`, `min_clearance_m`, `collisions`,
`first_collision_s` (gust). Exit
status 1 if a flight could not be flown.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from contract.setpoints import PositionSetpoint
from gcs.cli.output import emit_json
from sim_bridge.control.flight_tasks import Takeoff
from sim_bridge.core import SimCore
from sim_bridge.sih_plant import PlantFactory, secant_drag_n_per_m_s, sih_plant_factory
from sim_bridge.world import StepWind, World

VEHICLES = ("custom_hexa", "typhoon_h480")
WIND_STEP_M_S = 3.0
WIND_ON_S = 8.0
HOLD_NED_M = (0.0, 0.0, -2.0)
GUST_SCENARIO = "wind-gust-circle"
GUST_M_S = 7.0  # the scenario's gust (docs/scenarios.md)


def fly_wind_step_hold(vehicle: str, plant: PlantFactory | None = None,
                       wind_m_s: float = WIND_STEP_M_S) -> dict[str, float]:
    """Hold HOLD_NED_M; a north-going wind step of `wind_m_s` at WIND_ON_S; 30 s sampled at
    10 ms. Peak distance from the hold point [m], its horizontal and vertical maxima, and the
    largest distance in the last 5 s (the integrators' return)."""
    world = World(wind=(StepWind(((WIND_ON_S, (wind_m_s, 0.0, 0.0)),)),))
    core = SimCore(vehicle, world=world, plant=plant)
    core.arm()
    core.set_task(Takeoff(alt_m=-HOLD_NED_M[2]))
    for _ in range(100):
        core.step(40)
        if core.task.done:
            break
    if not core.task.done:
        raise RuntimeError(f"{vehicle}: takeoff did not complete")
    core.set_task(None)
    core.set_setpoint(PositionSetpoint(HOLD_NED_M))
    while core.t_s < WIND_ON_S:
        core.step(4)
    peak = peak_h = peak_v = end = 0.0
    steps = round(0.01 * core.physics_hz)
    n = 3000
    for i in range(n):
        core.step(steps)
        x, y, z = core.truth.pos_ned_m
        h = math.hypot(x - HOLD_NED_M[0], y - HOLD_NED_M[1])
        v = abs(z - HOLD_NED_M[2])
        d = math.hypot(h, v)
        peak, peak_h, peak_v = max(peak, d), max(peak_h, h), max(peak_v, v)
        if i >= n - 500:
            end = max(end, d)
    return {"peak_m": round(peak, 4), "peak_horizontal_m": round(peak_h, 4),
            "peak_vertical_m": round(peak_v, 4), "last_5_s_max_m": round(end, 4)}


def fly_gust_circle(plant: PlantFactory | None = None, controller: str = "velocity"
                    ) -> dict[str, Any]:
    """The `wind-gust-circle` scenario with `controller`, in-process, on `plant`."""
    from gcs.scenario.loader import load_scenario, resolve
    from gcs.scenario.run import run_scenario

    scenario = load_scenario(resolve(GUST_SCENARIO)[0])
    result = run_scenario(scenario, controller, plots=False, plant=plant)
    if result.error:
        raise RuntimeError(f"{GUST_SCENARIO}: {result.error}")
    m = dict(result.metrics)
    events = m.get("collision_events") or []
    m["first_collision_s"] = events[0]["t_s"] if events else None
    return {key: m.get(key) for key in ("max_deviation_m", "reconverge_s",
                                          "max_altitude_error_m", "max_altitude_m",
                                          "min_clearance_m", "collisions",
                                          "first_collision_s")}


def run(progress: bool = False, **_: Any) -> dict[str, Any]:
    """Every flight on both plants: {"wind_step": {vehicle: {...}}, "gust_circle": {...}}."""
    from airframe.spec import load_vehicle_spec

    def say(text: str) -> None:
        if progress:
            sys.stderr.write(f"sih_reference: {text}\n")
            sys.stderr.flush()

    wind: dict[str, Any] = {}
    for vehicle in VEHICLES:
        say(f"wind step, {vehicle}")
        spec = load_vehicle_spec(vehicle)
        wind[vehicle] = {
            "sih_kdv_n_per_m_s": round(secant_drag_n_per_m_s(spec, WIND_STEP_M_S), 4),
            "jsbsim": fly_wind_step_hold(vehicle),
            "sih": fly_wind_step_hold(vehicle, sih_plant_factory(WIND_STEP_M_S)),
        }
    say("gust circle, JSBSim airframe")
    gust_jsb = fly_gust_circle()
    say("gust circle, SIH equations")
    gust_sih = fly_gust_circle(sih_plant_factory(GUST_M_S))
    say("gust circle, trajectory tracking, both plants")
    traj = {"jsbsim": fly_gust_circle(controller="trajectory"),
            "sih": fly_gust_circle(sih_plant_factory(GUST_M_S), "trajectory")}
    return {"wind_step_m_s": WIND_STEP_M_S, "wind_step": wind,
            "gust_m_s": GUST_M_S, "gust_circle": {"jsbsim": gust_jsb, "sih": gust_sih},
            "gust_circle_trajectory": traj}


def main(argv: list[str] | None = None) -> int:
    """CLI entry: a table, or one JSON object with --json."""
    parser = argparse.ArgumentParser(prog="python -m bench.sih_reference_bench",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    try:
        figures = run(progress=True)
    except RuntimeError as exc:
        if args.json:
            emit_json({"error": str(exc)})
        else:
            sys.stderr.write(f"error: {exc}\n")
        return 1
    if args.json:
        emit_json(figures)
        return 0
    for vehicle, row in figures["wind_step"].items():
        for plant in ("jsbsim", "sih"):
            sys.stdout.write(f"wind step {vehicle:13s} {plant:6s} {row[plant]}\n")
    for plant in ("jsbsim", "sih"):
        sys.stdout.write(f"gust circle {plant:6s} {figures['gust_circle'][plant]}\n")
        sys.stdout.write(f"  trajectory {figures['gust_circle_trajectory'][plant]}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
