"""PX4-like cascade (pure): attitude law vs a reference built from the frame helpers, limits,
priorities, anti-windup, parameters."""

from __future__ import annotations

import math
import random

import pytest

from airframe.params import load_vehicle_params
from airframe.spec import load_vehicle_spec
from contract.frames import (
    attitude_from_body_z,
    quat_between,
    quat_conj,
    quat_dcm_z,
    quat_from_euler,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_to_euler,
    yaw_of,
)
from sim_bridge.control.cascade import Cascade, limit_xy_priority
from sim_bridge.control.cascade_gains import CascadeGains, param_value
from sim_bridge.control.mixer import HexaMixer


def make(vehicle: str = "custom_hexa") -> Cascade:
    spec = load_vehicle_spec(vehicle)
    return Cascade(HexaMixer.from_spec(spec), load_vehicle_params(vehicle),
                   spec.hover_thrust_norm)


def reference_attitude(g: CascadeGains, q, qd, yaw_rate_ff=0.0):
    """PX4's attitude law written with the (slow) frame helpers."""
    q_red = quat_between(quat_dcm_z(q), quat_dcm_z(qd))
    q_red = quat_mul(q_red, q) if abs(q_red[1]) <= 1 - 1e-5 and abs(q_red[2]) <= 1 - 1e-5 \
        else qd
    q_mix = quat_mul(quat_conj(q_red), qd)
    if q_mix[0] < 0:
        q_mix = tuple(-v for v in q_mix)
    w = g.yaw_weight
    q_d = quat_mul(q_red, (math.cos(w * math.acos(min(q_mix[0], 1.0))), 0.0, 0.0,
                           math.sin(w * math.asin(max(min(q_mix[3], 1.0), -1.0)))))
    q_e = quat_mul(quat_conj(q), q_d)
    s = 2.0 if q_e[0] >= 0 else -2.0
    k = (g.att_p[0], g.att_p[1], g.att_p[2] / w)
    rate = [s * q_e[i + 1] * k[i] for i in range(3)]
    ez_body = quat_rotate(quat_conj(q), (0.0, 0.0, 1.0))
    rate = [rate[i] + ez_body[i] * yaw_rate_ff for i in range(3)]
    return [max(-g.rate_max[i], min(g.rate_max[i], rate[i])) for i in range(3)]


def test_attitude_law_matches_the_reference():
    c = make()
    rng = random.Random(11)
    for _ in range(500):
        q = quat_from_euler(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3))
        qd = quat_from_euler(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3))
        ff = rng.uniform(-1, 1)
        assert c.update_attitude(q, qd, ff) == pytest.approx(
            reference_attitude(c.gains, q, qd, ff), abs=1e-9)


def test_small_errors_give_p_gain_times_error_on_each_axis():
    c = make()
    g = c.gains
    level = (1.0, 0.0, 0.0, 0.0)
    for axis, angles in enumerate([(0.01, 0, 0), (0, 0.01, 0), (0, 0, 0.01)]):
        rate = c.update_attitude(level, quat_from_euler(*angles))
        # the yaw weight scales the yaw error and divides the gain: net gain MC_YAW_P
        assert rate[axis] == pytest.approx(g.att_p[axis] * 0.01, rel=2e-3)


def test_rate_limits_apply():
    c = make()
    rate = c.update_attitude((1.0, 0.0, 0.0, 0.0), quat_from_euler(1.2, 0.0, 0.0))
    assert rate[0] == pytest.approx(c.gains.rate_max[0])


def test_attitude_from_thrust_direction_and_yaw():
    rng = random.Random(2)
    for _ in range(200):
        v = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), 1.0]
        n = math.sqrt(sum(x * x for x in v))
        bz = tuple(x / n for x in v)
        yaw = rng.uniform(-3, 3)
        q = attitude_from_body_z(bz, yaw)
        assert quat_dcm_z(q) == pytest.approx(bz, abs=1e-9)
        # the heading of the body x axis projected on the horizontal is yaw
        assert math.remainder(yaw_of(q) - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        r, p, y = quat_to_euler(q)
        assert quat_normalize(quat_from_euler(r, p, y)) == pytest.approx(q, abs=1e-9)


def test_horizontal_velocity_limit_gives_the_position_correction_priority():
    # correction alone within the limit: feed-forward gets the rest
    vx, vy = limit_xy_priority(0.6, 0.0, 0.0, 2.0, 1.0)
    assert math.hypot(vx, vy) == pytest.approx(1.0)
    assert vx == pytest.approx(0.6)
    # correction beyond the limit: clipped, feed-forward dropped
    assert limit_xy_priority(3.0, 4.0, 1.0, 0.0, 2.0) == pytest.approx((1.2, 1.6))
    # both inside: unchanged sum
    assert limit_xy_priority(0.1, 0.2, 0.3, -0.1, 5.0) == pytest.approx((0.4, 0.1))


def test_thrust_vector_respects_tilt_and_thrust_limits():
    c = make()
    g = c.gains
    # a huge horizontal acceleration demand: tilt limited exactly to MPC_TILTMAX_AIR
    q, thrust = c.update_position(0.01, (0, 0, -2), (0, 0, 0), None, (0, 0, 0), (50.0, 0, 0),
                                  0.0, False)
    tx, ty, tz = c.thrust_sp
    assert math.atan2(math.hypot(tx, ty), -tz) == pytest.approx(g.tilt_max_rad)
    assert thrust <= g.thr_max + 1e-12
    # a strong descent demand: collective never below MPC_THR_MIN
    c.reset()
    _, thrust = c.update_position(0.01, (0, 0, -2), (0, 0, 0), None, (0, 0, 50.0), None, 0.0,
                                  False)
    assert thrust == pytest.approx(g.thr_min)
    # the velocity setpoint is limited to MPC_Z_VEL_MAX_DN
    assert c.vel_sp[2] == pytest.approx(g.vel_max_down)


def test_vertical_integrator_freezes_at_the_thrust_limit_and_resets_when_landed():
    c = make()
    for _ in range(100):
        c.update_position(0.01, (0, 0, -2), (0, 0, 0), None, (0, 0, 50.0), None, 0.0, False)
    assert c.vel_int[2] == 0.0  # minimum thrust reached: no further downward windup
    for _ in range(100):
        c.update_position(0.01, (0, 0, -2), (0.3, 0, 0), None, (0, 0, 0), None, 0.0, False)
    assert c.vel_int[0] < 0.0
    c.update_position(0.01, (0, 0, 0), (0.3, 0, 0), None, (0, 0, 0), None, 0.0, True)
    assert c.vel_int == [0.0, 0.0, 0.0]


def test_rate_integrator_stops_in_the_saturated_direction_and_when_landed():
    c = make()
    dt = 0.0025
    for _ in range(400):
        c.update_rates(dt, (0.0, 0.0, 0.0), (0.0, 0.0, 0.5), 0.5, landed=True)
    assert c.rate_int == [0.0, 0.0, 0.0]
    for _ in range(400):
        c.update_rates(dt, (0.0, 0.0, 0.0), (0.0, 0.0, 0.5), 0.5, landed=False)
    assert 0.0 < c.rate_int[2] <= c.gains.rate_int_lim[2]
    c.reset()
    # full collective plus a big yaw demand: the mixer cannot give yaw, so no yaw windup
    for _ in range(400):
        c.update_rates(dt, (0.0, 0.0, 0.0), (0.0, 0.0, 3.0), 1.0, landed=False)
    first = c.rate_int[2]
    for _ in range(400):
        c.update_rates(dt, (0.0, 0.0, 0.0), (0.0, 0.0, 3.0), 1.0, landed=False)
    assert c.rate_int[2] == first


def test_parameters_are_read_by_px4_name_with_firmware_defaults():
    ps = load_vehicle_params("custom_hexa")
    g = CascadeGains.from_params(ps)
    assert g.vel_p[0] == ps.get("MPC_XY_VEL_P_ACC")
    assert g.rate_p[0] == ps.get("MC_ROLLRATE_K") * ps.get("MC_ROLLRATE_P")
    assert g.rate_max[2] == pytest.approx(math.radians(ps.get("MC_YAWRATE_MAX")))
    bare = ps.copy()
    if "MPC_VELD_LP" in bare:
        bare.remove("MPC_VELD_LP")
    assert param_value(bare, "MPC_VELD_LP") == 5.0  # absent: PX4's default from param_meta
    with pytest.raises(KeyError, match="NOT_A_PARAM"):
        param_value(ps, "NOT_A_PARAM")
    typhoon = CascadeGains.from_params(load_vehicle_params("typhoon_h480"))
    assert typhoon.vel_p[0] == 3.0 and typhoon.att_p[0] == 9.0


def test_hover_estimate_is_taken_when_valid_and_converges():
    """PX4's estimator (MPC_USE_HTE): the controller keeps its hover thrust until the
    estimate has been valid for 2 s, then follows it to the true hover thrust."""
    c = make()
    start = c.hover_thrust
    true_hover = 0.8 * start
    taken_s = None
    for k in range(3000):
        c.update_position(0.01, (0, 0, -2), (0, 0, 0), (0, 0, -2), None, None, 0.0, False)
        # the vehicle accelerates as if its hover thrust were true_hover (level)
        thrust_up = -c.thrust_sp[2]
        acc_down = 9.80665 * (1.0 - thrust_up / true_hover)
        c.update_hover_estimate(0.01, acc_down, False, thrust_up, height_m=2.0)
        if taken_s is None and c.hover_thrust != start:
            taken_s = (k + 1) * 0.01
    assert 2.0 <= taken_s <= 2.2  # PX4's 2 s validity hysteresis (valid from the first steps)
    assert c.hover_thrust == pytest.approx(true_hover, rel=2e-3)


def test_hover_estimate_waits_for_the_air_and_resets_when_disarmed():
    c = make()
    start = c.hover_thrust
    for _ in range(500):  # 0.8 m above the ground: PX4 is not "in air" below 1 m
        c.update_hover_estimate(0.01, -2.0, False, 0.8 * start, height_m=0.8)
    assert c.hover_thrust == start and not c.hte.valid
    for _ in range(500):
        c.update_hover_estimate(0.01, -2.0, False, 0.8 * start, height_m=1.5)
    assert c.hte.valid and c.hover_thrust < start
    learnt = c.hover_thrust
    c.update_hover_estimate(0.01, 0.0, True, 0.0, height_m=0.0, armed=False)
    # disarmed: the estimator starts again from MPC_THR_HOVER, the controller keeps its value
    assert not c.hte.valid and c.hte.hover_thrust == pytest.approx(0.207)
    assert c.hover_thrust == learnt


def test_hover_thrust_update_shifts_the_integral_as_px4():
    """PX4's updateHoverThrust: vertical integral += (new - old) g / new, so the output is
    unchanged at zero vertical acceleration setpoint and moves by acc_z (new - old) / g."""
    c = make()
    pc = c.pc
    for az_i in (0.0, 1.5):
        c.reset()
        c.hover_thrust_estimate = 0.2  # the hover thrust the controller flies with
        pc.vel_int[2] = az_i  # the vertical acceleration setpoint is the integral here
        c.update_position(0.0, (0, 0, -2), (0, 0, 0), (None, None, None), (0, 0, 0), None,
                          0.0, False)
        before = c.thrust_sp[2]
        pc.update_hover_thrust(0.25)
        c.hover_thrust_estimate = pc.hover_thrust
        c.update_position(0.0, (0, 0, -2), (0, 0, 0), (None, None, None), (0, 0, 0), None,
                          0.0, False)
        assert c.thrust_sp[2] - before == pytest.approx(az_i * 0.05 / 9.80665, abs=1e-12)


def test_per_axis_setpoints_follow_px4_and_invalid_ones_fly_the_failsafe():
    c = make()
    # velocity in x/y with an altitude: valid, the altitude is held by position control
    c.update_position(0.01, (0, 0, -2), (0, 0, 0), (None, None, -3.0), (0.5, 0.0, None),
                      None, 0.0, False)
    assert c.setpoint_valid
    assert c.vel_sp[0] == pytest.approx(0.5) and c.vel_sp[2] < 0.0  # climbing to -3 m
    # nothing on z: PX4 rejects it and flies its failsafe (stop, hold vertical speed)
    c.update_position(0.01, (0, 0, -2), (0, 0, 0), (1.0, 1.0, None), None, None, 0.0, False)
    assert not c.setpoint_valid
    assert c.vel_sp == pytest.approx((0.0, 0.0, 0.0))
    # acceleration only: the thrust follows the demanded acceleration
    c.reset()
    c.update_position(0.01, (0, 0, -2), (0, 0, 0), None, None, (1.0, 0.0, 0.0), 0.0, False)
    assert c.setpoint_valid
    tx, _, tz = c.thrust_sp
    assert tx == pytest.approx(-tz * 1.0 / 9.80665, rel=1e-6)
