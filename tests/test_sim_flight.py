"""Closed-loop behaviour of the simulated vehicle (JSBSim + PX4-like cascade), figures from
issue 3: hover, velocity step, wind step, estimate offset, collision, thesis circle."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from contract.frames import quat_dcm_z, tilt_of
from contract.setpoints import PositionSetpoint, VelocitySetpoint
from sim_bridge.control.flight_tasks import Hold, ReturnToLaunch, Takeoff
from sim_bridge.core import SimCore
from sim_bridge.jsbsim_model import AXIAL_ZERO_THRUST_M_S
from sim_bridge.simulation import Simulation
from sim_bridge.world import (
    Cylinder,
    DrydenTurbulence,
    EstimateOffset,
    EstimationModel,
    StepWind,
    World,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def airborne(vehicle: str = "custom_hexa", world: World | None = None, alt_m: float = 2.0,
             seed: int = 0) -> SimCore:
    """A vehicle that took off to alt_m and held there for 3 s."""
    core = SimCore(vehicle, world=world, seed=seed)
    core.arm()
    core.set_task(Takeoff(alt_m=alt_m))
    for _ in range(100):
        core.step(40)
        if core.task.done:
            break
    assert core.task.done, "takeoff did not complete"
    core.set_task(None)
    core.set_setpoint(PositionSetpoint((0.0, 0.0, -alt_m)))
    core.step(int(3 * core.physics_hz))
    return core


def sample(core: SimCore, duration_s: float, every_s: float = 0.01) -> dict[str, np.ndarray]:
    n = max(1, round(every_s * core.physics_hz))
    rows = {"t": [], "pos": [], "vel": [], "q": []}
    for _ in range(round(duration_s / every_s)):
        core.step(n)
        tr = core.truth
        rows["t"].append(core.t_s)
        rows["pos"].append(tr.pos_ned_m)
        rows["vel"].append(tr.vel_ned_m_s)
        rows["q"].append(tr.q_wxyz)
    return {k: np.array(v) for k, v in rows.items()}


@pytest.mark.parametrize("vehicle", ["custom_hexa", "typhoon_h480"])
def test_hover_30_s_holds_altitude_and_position(vehicle):
    # calm air as in the issue, with an EKF-like noisy estimate (1 cm, 2 cm/s, seeded)
    world = World(estimation=EstimationModel(pos_noise_m=0.01, vel_noise_m_s=0.02))
    core = airborne(vehicle, world, alt_m=2.0)
    core.step(int(2 * core.physics_hz))  # settling
    s = sample(core, 30.0)
    alt_err = np.abs(-s["pos"][:, 2] - 2.0)
    drift = np.linalg.norm(s["pos"][:, :2] - s["pos"][0, :2], axis=1)
    assert alt_err.max() < 0.05, f"altitude error {alt_err.max():.3f} m"
    assert drift.max() < 0.10, f"horizontal drift {drift.max():.3f} m"


@pytest.mark.parametrize("vehicle", ["custom_hexa", "typhoon_h480"])
def test_velocity_step_settles_within_10_percent_in_under_2_s(vehicle):
    core = airborne(vehicle)
    tilt_max = math.radians(core.params.get("MPC_TILTMAX_AIR"))
    core.set_setpoint(VelocitySetpoint((1.0, 0.0, 0.0)))
    t0 = core.t_s
    s = sample(core, 4.0)
    speed_err = np.abs(s["vel"][:, 0] - 1.0)
    outside = np.nonzero(speed_err > 0.1)[0]
    settle_s = s["t"][outside[-1]] - t0 if len(outside) else 0.0
    assert settle_s < 2.0, f"settled after {settle_s:.2f} s"
    assert np.abs(s["vel"][:, 1:]).max() < 0.1
    tilts = [tilt_of(tuple(q)) for q in s["q"]]
    assert max(tilts) <= tilt_max


@pytest.mark.parametrize("tilt_deg", [20.0, 30.0])
def test_tilt_never_exceeds_mpc_tiltmax_air_in_a_hard_acceleration(tilt_deg):
    core = airborne("custom_hexa")
    core.set_param("MPC_TILTMAX_AIR", tilt_deg)
    core.set_setpoint(VelocitySetpoint((core.params.get("MPC_XY_VEL_MAX"), 0.0, 0.0)))
    tilts, sp_tilts = [], []
    for _ in range(300):
        core.step(4)
        tilts.append(math.degrees(tilt_of(tuple(core.truth.q_wxyz))))
        tx, ty, tz = core.cascade.thrust_sp
        sp_tilts.append(math.degrees(math.atan2(math.hypot(tx, ty), -tz)))
    assert max(sp_tilts) == pytest.approx(tilt_deg, abs=1e-6), "the limit should bind"
    assert max(tilts) <= tilt_deg + 0.5, f"tilt reached {max(tilts):.2f} deg"


def _wind_step_hold(vehicle: str, setpoint) -> dict[str, np.ndarray]:
    world = World(wind=(StepWind(((8.0, (3.0, 0.0, 0.0)),)),))
    core = airborne(vehicle, world)  # holds (0, 0, -2); the wind comes on at t = 8 s
    core.set_setpoint(setpoint)
    while core.t_s < 8.0:
        core.step(4)
    s = sample(core, 30.0)
    s["t"] = s["t"] - 8.0
    return s


@pytest.mark.parametrize("vehicle", ["custom_hexa", "typhoon_h480"])
def test_wind_step_in_position_hold_leans_into_it_and_integrators_bring_it_back(vehicle):
    s = _wind_step_hold(vehicle, PositionSetpoint((0.0, 0.0, -2.0)))
    err = np.linalg.norm(s["pos"] - np.array([0.0, 0.0, -2.0]), axis=1)
    assert err.max() > 0.2, "a 3 m/s step should visibly push the vehicle"
    assert err.max() < 1.0
    assert err[s["t"] > 15.0].max() < 0.1, "the integrators should bring it back within 0.1 m"
    # leaning into the wind: the thrust vector points against the air velocity (south)
    thrust_dir = -np.array(quat_dcm_z(tuple(s["q"][-1])))
    assert thrust_dir[0] < -0.05


# Issue 3 asked the 3 m/s wind-step hold within 0.5 m (a strict xfail here until issue 14):
# measured 0.555 m (custom_hexa) and 0.615 m (typhoon_h480). PX4's gains on PX4's own SIH
# equations with the same vehicles peak at 0.557 / 0.582 m, so the limit follows that
# reference: tests/test_sih_reference.py::test_wind_step_hold_follows_px4_sih_with_px4_gains.


@pytest.mark.parametrize("vehicle", ["custom_hexa", "typhoon_h480"])
def test_wind_step_with_zero_velocity_setpoint_drift_velocity_returns_to_zero(vehicle):
    s = _wind_step_hold(vehicle, VelocitySetpoint((0.0, 0.0, 0.0)))
    speed = np.linalg.norm(s["vel"], axis=1)
    assert speed.max() > 0.2, "the step should make it drift first"
    assert speed[s["t"] > 25.0].max() < 0.01


def test_estimate_offset_flies_displaced_in_truth_then_converges_after_the_correction():
    from gcs.mission.io import mission_from_dict
    from gcs.mission.sequencer import Sequencer

    # line north at 1.2 m; the estimate is 2 m east of the truth from 10 s to 60 s
    world = World(estimation=EstimationModel(offsets=(
        EstimateOffset(10.0, 60.0, (0.0, 2.0, 0.0)),)))
    core = airborne("custom_hexa", world, alt_m=1.2)
    mission = mission_from_dict({
        "schema": "streamline.mission/1", "name": "line",
        "defaults": {"speed": 0.2, "convergence_speed": 0.2, "k_f": 8.0},
        "segments": [{"type": "line", "start": [0, 0, -1.2], "end": [30, 0, -1.2]}],
    })
    seq = Sequencer(mission)

    def guidance(t, est):
        out = seq.step(est.pos_ned_m, t)
        return VelocitySetpoint(tuple(float(v) for v in out.vel_ned_m_s))

    rec = Simulation(core, guidance).run(duration_s=100.0)
    east_truth = rec.truth_pos_ned_m[:, 1]
    east_est = rec.estimate_pos_ned_m[:, 1]
    t = rec.t
    displaced = (t > 40.0) & (t < 60.0)
    assert np.abs(east_truth[displaced] + 2.0).max() < 0.1, "truth should be 2 m west"
    assert np.abs(east_est[displaced]).max() < 0.1, "the estimate stays on the path"
    converged = t > 85.0
    assert np.abs(east_truth[converged]).max() < 0.1, "after the correction it converges back"
    assert core.estimate_reset_counter == 2
    resets = [e for e in rec.events if e.kind == "estimate_reset"]
    assert [round(e.t_s) for e in resets] == [10, 60]


@pytest.mark.parametrize("policy", ["stop", "fall"])
def test_flying_through_a_cylinder_reports_exactly_one_collision_at_the_right_place(policy):
    pole = Cylinder((5.0, 0.0), 0.3, 4.0, "pole")
    core = airborne("custom_hexa", World(obstacles=(pole,), collision_policy=policy))
    radius = core.spec.radius_m
    rec = Simulation(core, lambda t, est: VelocitySetpoint((1.0, 0.0, 0.0))).run(duration_s=12)
    hits = [e for e in core.events if e.kind == "collision"]
    assert len(hits) == 1
    hit = hits[0]
    assert hit.detail == "pole"
    n, e, d = hit.position_ned_m
    # first contact: the vehicle's edge reaches the pole's surface (1 m/s, checked at 100 Hz)
    assert n == pytest.approx(5.0 - 0.3 - radius, abs=0.03)
    assert abs(e) < 0.05 and d == pytest.approx(-2.0, abs=0.1)
    if policy == "stop":
        assert core.stop_requested
        assert rec.t[-1] == pytest.approx(hit.t_s, abs=0.05)
    else:
        assert not core.armed and core.on_ground
        assert rec.t[-1] > hit.t_s + 5.0


def test_thesis_circle_rms_cross_track_below_5_cm_at_0_2_and_10_cm_at_1_0():
    from gcs.mission.io import mission_from_dict
    from gcs.offboard.inprocess import fly_mission

    raw = json.loads((EXAMPLES / "thesis-circle.json").read_text())
    results = {}
    for speed in (0.2, 1.0):
        raw["defaults"] = {"speed": speed, "convergence_speed": speed, "k_f": 8.0}
        r = fly_mission(mission_from_dict(raw), finish="hold")
        assert r.completed and not r.collisions
        results[speed] = r.cross_track_rms_m
    assert results[0.2] < 0.05, results
    assert results[1.0] < 0.10, results


def test_set_param_takes_effect_immediately():
    core = airborne("custom_hexa")
    core.set_setpoint(VelocitySetpoint((3.0, 0.0, 0.0)))
    core.step(int(3 * core.physics_hz))
    assert core.truth.vel_ned_m_s[0] > 2.5
    core.set_param("MPC_XY_VEL_MAX", 1.0)
    core.step(int(3 * core.physics_hz))
    assert core.truth.vel_ned_m_s[0] == pytest.approx(1.0, abs=0.1)


def test_return_to_launch_climbs_returns_lands_and_disarms():
    core = airborne("custom_hexa", alt_m=2.0)
    core.set_setpoint(PositionSetpoint((6.0, -4.0, -2.0)))
    core.step(int(10 * core.physics_hz))
    rtl = ReturnToLaunch(return_alt_m=4.0, descend_alt_m=3.0, land_delay_s=1.0)
    core.set_task(rtl)
    max_alt = 0.0
    stages = []
    for _ in range(90):
        core.step(int(core.physics_hz))
        max_alt = max(max_alt, -core.truth.pos_ned_m[2])
        if not stages or stages[-1] != rtl.stage:
            stages.append(rtl.stage)
        if not core.armed:
            break
    assert not core.armed and rtl.done
    assert stages == ["climb", "return", "descend", "loiter", "land"]
    assert 3.8 < max_alt < 4.4
    assert np.linalg.norm(core.truth.pos_ned_m[:2]) < 0.3


def test_hold_task_keeps_the_position_where_it_started():
    core = airborne("custom_hexa")
    core.set_setpoint(VelocitySetpoint((1.0, 0.0, 0.0)))
    core.step(int(2 * core.physics_hz))
    core.set_task(Hold())
    core.step(int(8 * core.physics_hz))
    start = core.task.position_ned_m
    assert np.linalg.norm(core.estimate.pos_ned_m - np.array(start)) < 0.05
    assert start[0] > 1.0


def test_same_seed_same_flight_different_seed_different_turbulence():
    world = World(wind=(DrydenTurbulence((1.0, 1.0, 0.3), (10.0, 10.0, 3.0), 3.0),))
    a = airborne("custom_hexa", world, seed=1)
    b = airborne("custom_hexa", world, seed=1)
    c = airborne("custom_hexa", world, seed=2)
    for core in (a, b, c):
        core.step(int(5 * core.physics_hz))
    assert np.array_equal(a.truth.pos_ned_m, b.truth.pos_ned_m)
    assert not np.array_equal(a.truth.pos_ned_m, c.truth.pos_ned_m)


def test_attitude_setpoint_is_flown_by_the_attitude_and_rate_loops():
    from contract.frames import quat_from_euler, quat_to_euler
    from contract.setpoints import AttitudeSetpoint

    core = airborne("custom_hexa")
    hover = core.cascade.hover_thrust
    q = quat_from_euler(math.radians(10.0), 0.0, 0.0)
    core.set_setpoint(AttitudeSetpoint(q, hover / math.cos(math.radians(10.0))))
    core.step(int(1.5 * core.physics_hz))
    roll, pitch, _ = quat_to_euler(tuple(core.truth.q_wxyz))
    assert math.degrees(roll) == pytest.approx(10.0, abs=0.5)
    assert abs(math.degrees(pitch)) < 0.5
    assert core.truth.vel_ned_m_s[1] > 0.5  # rolled right: accelerating east


def test_rate_setpoint_is_flown_by_the_rate_loop():
    from contract.setpoints import RateSetpoint

    core = airborne("custom_hexa")
    core.set_setpoint(RateSetpoint((0.0, 0.0, 1.0), core.cascade.hover_thrust))
    core.step(int(1.0 * core.physics_hz))
    p, q, r = core.truth.omega_frd_rad_s
    assert r == pytest.approx(1.0, abs=0.05) and abs(p) < 0.05 and abs(q) < 0.05


def test_thrust_moment_setpoint_goes_straight_into_the_mixer():
    from contract.setpoints import ThrustMomentSetpoint

    core = airborne("custom_hexa")
    weight = core.spec.mass_kg * 9.80665
    core.set_setpoint(ThrustMomentSetpoint(1.2 * weight, (0.0, 0.0, 0.0)))
    core.step(int(0.5 * core.physics_hz))
    total = float(np.sum(core.rotor_thrusts_n))
    # level and climbing in still air: the rotors deliver the command times Gazebo's axial
    # factor 1 - |climb speed| / 25 m/s (sim_bridge/jsbsim_model.py)
    axial = 1.0 - abs(core.truth.vel_ned_m_s[2]) / AXIAL_ZERO_THRUST_M_S
    assert total == pytest.approx(1.2 * weight * axial, rel=1e-3)
    assert core.truth.vel_ned_m_s[2] < -0.5  # climbing
    roll_moment = 0.01
    core.set_setpoint(ThrustMomentSetpoint(weight, (roll_moment, 0.0, 0.0)))
    core.step(int(0.2 * core.physics_hz))  # motors settle (tau <= 30 ms)
    axial = 1.0 - abs(core.truth.vel_ned_m_s[2]) / AXIAL_ZERO_THRUST_M_S  # still climbing
    assert core.mixer.wrench(core.rotor_thrusts_n)[1] == pytest.approx(roll_moment * axial,
                                                                       rel=5e-3)
    w0 = core.truth.omega_frd_rad_s[0]
    core.step(int(0.05 * core.physics_hz))
    # open loop: p' = M / Ixx, no controller fighting back
    p_dot = (core.truth.omega_frd_rad_s[0] - w0) / 0.05
    assert p_dot == pytest.approx(roll_moment * axial / core.spec.inertia_kg_m2[0][0], rel=0.03)


def test_velocity_setpoint_yaw_and_yaw_rate():
    from contract.frames import yaw_of

    core = airborne("custom_hexa")
    core.set_setpoint(VelocitySetpoint((0.0, 0.0, 0.0), yaw_rad=math.radians(90.0)))
    core.step(int(4 * core.physics_hz))
    assert math.degrees(yaw_of(tuple(core.truth.q_wxyz))) == pytest.approx(90.0, abs=1.0)
    core.set_setpoint(VelocitySetpoint((0.0, 0.0, 0.0), yaw_rate_rad_s=0.5))
    core.step(int(2 * core.physics_hz))
    assert core.truth.omega_frd_rad_s[2] == pytest.approx(0.5, abs=0.05)
    assert np.linalg.norm(core.truth.vel_ned_m_s) < 0.05
