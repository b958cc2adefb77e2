"""The coefficient planner in flight (lockstep in-process, JSBSim + the PX4-like cascade,
simulated time: not sensitive to load): the stop distance holds for 0.2-2 m/s on both
vehicles, a wall beside the path never stops the vehicle (and the planner changes nothing
then, bit for bit), a false echo does not stop it, a dropout slows it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.planner_flight import fly
from gcs.scenario.loader import load_scenario, scenario_from_dict

Z = -1.2
PLANNER = {"decel_m_s2": 1.0, "latency_s": 0.35, "keep_m": 0.5, "half_width_m": 0.6}
SENSORS = {"rangefinder": {"max_m": 12.0, "rate_hz": 20.0, "noise_m": 0.02},
           "scanner": {"max_m": 10.0, "rate_hz": 10.0, "noise_m": 0.02}, "latency_s": 0.05}


def _scenario(speed: float, box_n: float, vehicle: str, obstacles=None, end_s=None,
              sensors=None) -> object:
    travel = box_n / speed + 2.0
    obs = obstacles if obstacles is not None else [
        {"type": "box", "name": "box", "min_ned_m": [box_n, -0.5, -2.0],
         "max_ned_m": [box_n + 1.0, 0.5, 0.0]}]
    return scenario_from_dict({
        "schema": "streamline.scenario/1", "name": "stop-test", "vehicle": vehicle,
        "mission": {"schema": "streamline.mission/1", "name": "line",
                    "defaults": {"speed": speed, "convergence_speed": 0.5, "k_f": 4.0},
                    "segments": [{"type": "line", "start": [0, 0, Z],
                                  "end": [box_n + 6.0, 0, Z]}],
                    "geofence": {"max_horizontal_m": 40.0, "max_altitude_m": 5.0,
                                 "min_altitude_m": 0.0}},
        "world": {"obstacles": obs, "sensors": sensors or SENSORS},
        "start_s": 10.0, "end_s": end_s or 10.0 + travel + 6.0, "release_ramp_s": 1.0,
        "travel_planner": PLANNER, "expect": {"collision": False},
        "controllers": {"velocity": {}}})


CASES = [(v, veh) for veh in ("custom_hexa", "typhoon_h480") for v in (0.2, 0.5, 1.0, 2.0)]


@pytest.mark.parametrize(("speed", "vehicle"), CASES, ids=[f"{v}-{n}" for n, v in CASES])
def test_stop_distance_holds(speed: float, vehicle: str) -> None:
    box_n = max(2.5, 5.0 * speed)
    tr = fly(_scenario(speed, box_n, vehicle), "pf+planner")
    assert tr.collisions == 0
    north = np.array(tr.pos)[:, 0]
    face_gap = box_n - north  # vehicle centre to the box's face [m]
    planned = PLANNER["keep_m"] + PLANNER["half_width_m"]  # where it plans to stop
    # it reached its cruise speed, stopped, and waited
    assert max(tr.speed) > 0.9 * speed
    assert tr.state[-1] == "waiting" and tr.speed[-1] < 0.05
    # never closer than the plan less the measured tracking overshoot (< 0.12 m here)
    assert face_gap.min() > planned - 0.2, face_gap.min()
    # and not far short of it (stopping early would waste the aisle)
    assert face_gap[-1] < planned + 0.35, face_gap[-1]


def _aisle(sensors_extra=None):
    walls = [{"type": "box", "name": "east", "min_ned_m": [-3, 1.5, -3],
              "max_ned_m": [20, 1.8, 0]},
             {"type": "box", "name": "west", "min_ned_m": [-3, -1.8, -3],
              "max_ned_m": [20, -1.5, 0]}]
    return _scenario(1.0, 8.0, "typhoon_h480", obstacles=walls, end_s=30.0,
                     sensors={**SENSORS, **(sensors_extra or {})})


def test_a_wall_beside_the_path_never_stops_it_and_changes_nothing() -> None:
    sc = _aisle()
    on, off = fly(sc, "pf+planner"), fly(sc, "pf")
    assert set(on.state) <= {"clear", "dropout"}
    assert on.state.count("dropout") <= 5  # before the first frames (< 0.1 s)
    assert min(on.cap) > 1.0
    assert on.collisions == 0
    # cross-track with the planner on equals off: the same flight, bit for bit
    assert np.array_equal(np.array(on.pos), np.array(off.pos))


def test_a_false_echo_does_not_stop_it() -> None:
    echo = {"false_echoes": [
        {"sensor": "scanner", "t_s": 16.0, "bearing_deg": 0.0, "distance_m": 0.9},
        {"sensor": "rangefinder", "t_s": 16.0, "bearing_deg": 0.0, "distance_m": 0.9}]}
    tr = fly(_aisle(echo), "pf+planner")
    t16 = [s for t, s in zip(tr.t, tr.state, strict=True) if 5.0 < t < 8.0]
    assert set(t16) == {"clear"}
    sp = [v for t, v in zip(tr.t, tr.speed, strict=True) if 5.0 < t < 8.0]
    assert min(sp) > 0.9


def test_a_dropout_slows_it_to_the_safe_speed() -> None:
    drop = {"dropouts": [{"sensor": "all", "t_start_s": 15.0, "t_end_s": 20.0}]}
    tr = fly(_aisle(drop), "pf+planner")
    t = np.array(tr.t) + 10.0
    sp = np.array(tr.speed)
    during = (t > 17.0) & (t < 20.0)
    assert {s for s, d in zip(tr.state, during, strict=True) if d} == {"dropout"}
    assert sp[during].max() < 0.3 + 0.05
    after = (t > 24.0) & (t < 26.0)
    assert sp[after].min() > 0.9  # full speed again
    assert not math.isnan(sp.max())


def test_the_builtin_planner_scenarios_load() -> None:
    from bench.coefficient_planner_bench import ORDER, SCENARIO_DIR

    for name in ORDER:
        sc = load_scenario(SCENARIO_DIR / f"{name}.json")
        assert sc.travel_planner is not None and sc.world.sensors is not None
