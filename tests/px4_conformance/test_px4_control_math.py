"""PX4 ControlMathTest.cpp (src/modules/mc_pos_control/PositionControl/), translated case by
case: same inputs, expected values and tolerances, run on sim_bridge.control.control_math.

Read from PX4/PX4-Autopilot at commit 1a0ba92f (the one stored version of the file's nine
cases; the cases are unchanged across the stored history of the test)."""

from __future__ import annotations

import math

from px4_expect import euler, float_eq, mat_eq, near

from sim_bridge.control.control_math import (
    add_if_not_nan,
    constrain_xy,
    cross_sphere_line,
    limit_tilt,
    thrust_to_attitude,
)

DEG = math.pi / 180.0
Z = (0.0, 0.0, 1.0)


def normalized(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v)


def angle_to_z(v):
    return math.acos(max(-1.0, min(1.0, v[2])))


def length(v):
    return math.sqrt(sum(c * c for c in v))


def test_LimitTiltUnchanged():
    body = normalized((0.0, 0.0, 1.0))
    assert mat_eq(limit_tilt(body, Z, 45 * DEG), body)
    body = normalized((0.0, 0.1, 1.0))
    assert mat_eq(limit_tilt(body, Z, 45 * DEG), body)


def test_LimitTiltOpposite():
    body = limit_tilt(normalized((0.0, 0.0, -1.0)), Z, 45 * DEG)
    assert near(angle_to_z(body) / DEG, 45.0, 1e-4)
    assert float_eq(length(body), 1.0)


def test_LimitTiltAlmostOpposite():
    body = limit_tilt(normalized((0.001, 0.0, -1.0)), Z, 45 * DEG)
    assert near(angle_to_z(body) / DEG, 45.0, 1e-4)
    assert float_eq(length(body), 1.0)


def test_LimitTilt45degree():
    s = math.sqrt(0.5)
    assert mat_eq(limit_tilt((1.0, 0.0, 0.0), Z, 45 * DEG), (s, 0.0, s))
    assert mat_eq(limit_tilt((0.0, 1.0, 0.0), Z, 45 * DEG), (0.0, s, s))


def test_LimitTilt10degree():
    body = limit_tilt(normalized((1.0, 1.0, 0.1)), Z, 10 * DEG)
    assert near(angle_to_z(body) / DEG, 10.0, 1e-4)
    assert float_eq(length(body), 1.0)
    assert float_eq(body[0], body[1])
    body = limit_tilt((1.0, 2.0, 0.2), Z, 10 * DEG)  # unnormalised input, as in PX4's case
    assert near(angle_to_z(body) / DEG, 10.0, 1e-4)
    assert float_eq(length(body), 1.0)
    assert float_eq(2.0 * body[0], body[1])


def test_ThrottleAttitudeMapping():
    # thrust straight up: level, full collective
    q, thrust_body = thrust_to_attitude((0.0, 0.0, -1.0), 0.0)
    assert float_eq(q[0], 1.0) and float_eq(q[1], 0.0)
    assert float_eq(q[2], 0.0) and float_eq(q[3], 0.0)
    assert float_eq(thrust_body[2], -1.0)
    # same with 90 deg yaw: only yaw changes
    q, thrust_body = thrust_to_attitude((0.0, 0.0, -1.0), math.pi / 2)
    phi, theta, psi = euler(q)
    assert float_eq(phi, 0.0) and float_eq(theta, 0.0) and float_eq(psi, math.pi / 2)
    assert float_eq(thrust_body[2], -1.0)
    # thrust straight down: roll 180 (Euler order roll, pitch, yaw)
    q, thrust_body = thrust_to_attitude((0.0, 0.0, 1.0), math.pi / 2)
    phi, theta, psi = euler(q)
    assert float_eq(abs(phi), math.pi)
    assert float_eq(theta, 0.0) and float_eq(psi, math.pi / 2)
    assert float_eq(thrust_body[2], -1.0)


def test_ConstrainXYPriorities():
    vmax = 5.0
    v0 = (vmax, 0.0)
    v1 = (v0[1], -v0[0])
    r = constrain_xy(v0, v1, vmax)  # v0 already at max
    assert float_eq(r[0], vmax) and float_eq(r[1], 0.0)
    r = constrain_xy((0.0, 0.0), v1, vmax)  # |v1| beyond max, v0 zero
    assert float_eq(r[1], -vmax) and float_eq(r[0], 0.0)
    v0, v1 = (0.5, 0.5), (0.5, -0.5)
    r = constrain_xy(v0, v1, vmax)
    assert float_eq(math.hypot(r[0] - (v0[0] + v1[0]), r[1] - (v0[1] + v1[1])), 0.0)
    v0, v1 = (4.0, 0.0), (0.0, -4.0)  # both beyond max together, perpendicular
    r = constrain_xy(v0, v1, vmax)
    assert float_eq(r[0], v0[0]) and r[0] > 0.0
    assert float_eq(r[1], -math.sqrt(vmax * vmax - v0[0] * v0[0]))


def test_CrossSphereLine():
    prev, curr = (0.0, 0.0, 0.0), (0.0, 0.0, 2.0)
    cases = [  # (center, expected crossing, expected target)
        ((0.0, 0.0, -0.5), True, (0.0, 0.0, 0.5)),    # on line, near, before previous
        ((0.0, 0.0, 1.0), True, (0.0, 0.0, 2.0)),     # on line, near, before target
        ((0.0, 0.0, 2.5), True, (0.0, 0.0, 2.0)),     # on line, near, after target
        ((0.0, 0.5, -0.5), True, (0.0, 0.0, 0.366025388)),  # near, before previous
        ((0.0, 0.5, 1.0), True, (0.0, 0.0, 1.866025448)),   # near, before target
        ((0.0, 0.5, 2.5), True, (0.0, 0.0, 2.0)),     # near, after target
        ((0.0, 2.0, -0.5), False, (0.0, 0.0, 0.0)),   # far, before previous
        ((0.0, 2.0, 1.0), False, (0.0, 0.0, 1.0)),    # far, before target
        ((0.0, 2.0, 2.5), False, (0.0, 0.0, 2.0)),    # far, after target
    ]
    for center, crosses, target in cases:
        ok, res = cross_sphere_line(center, 1.0, prev, curr)
        assert ok is crosses, center
        assert mat_eq(res, target), (center, res)


def test_addIfNotNan():
    v = add_if_not_nan(1.0, 2.0)
    assert v == 3.0
    v = add_if_not_nan(v, math.nan)  # a NaN summand has no influence
    assert v == 3.0
    v = add_if_not_nan(math.nan, math.nan)  # both NaN stays NaN
    assert math.isnan(v)
    v = add_if_not_nan(v, 3.0)  # a value added to NaN overwrites it
    assert v == 3.0
