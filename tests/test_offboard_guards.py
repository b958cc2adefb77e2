"""Safety guards: speed clamp, altitude band, geofence barrier, position clamp, staleness."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contract.setpoints import PositionSetpoint, RateSetpoint, VelocitySetpoint
from gcs.offboard.guidance.guards import (
    CircleFence,
    PolygonFence,
    SafetyLimits,
    check_point,
    clamp_position,
    guard_setpoint,
    guard_velocity,
    telemetry_staleness,
)

SQUARE = PolygonFence(((-10.0, -10.0), (10.0, -10.0), (10.0, 10.0), (-10.0, 10.0)), "square")
OPEN = SafetyLimits(max_speed_m_s=5.0, alt_floor_m=None, alt_ceiling_m=None, margin_m=0.5)


def test_far_from_every_limit_the_setpoint_is_untouched():
    limits = SafetyLimits(fences=(SQUARE,), max_speed_m_s=3.0)
    v, applied = guard_velocity(np.array([1.0, -0.5, -0.2]), np.array([0.0, 0.0, -5.0]), limits)
    assert applied == ()
    np.testing.assert_allclose(v, [1.0, -0.5, -0.2])


def test_speed_clamp_keeps_direction():
    limits = SafetyLimits(
        max_speed_m_s=2.5, max_up_m_s=10.0, max_down_m_s=10.0, alt_floor_m=None, alt_ceiling_m=None
    )
    v, applied = guard_velocity(np.array([3.0, 4.0, 0.0]), np.zeros(3), limits)
    assert "speed" in applied
    assert np.linalg.norm(v) == pytest.approx(2.5)
    np.testing.assert_allclose(v / np.linalg.norm(v), [0.6, 0.8, 0.0])


def test_vertical_rate_limits():
    limits = SafetyLimits(
        max_speed_m_s=10.0, max_up_m_s=1.5, max_down_m_s=1.0, alt_floor_m=None, alt_ceiling_m=None
    )
    up, a_up = guard_velocity(np.array([0.0, 0.0, -4.0]), np.zeros(3), limits)
    down, a_down = guard_velocity(np.array([0.0, 0.0, 4.0]), np.zeros(3), limits)
    assert up[2] == pytest.approx(-1.5) and "climb rate" in a_up
    assert down[2] == pytest.approx(1.0) and "descent rate" in a_down


def test_ceiling_barrier_allows_approach_proportional_to_room_and_pushes_back_above():
    limits = SafetyLimits(alt_floor_m=None, alt_ceiling_m=10.0, margin_m=0.5, barrier_gain_1_s=1.0)
    # 2 m below the ceiling's margin: climbing at most 2 m/s... but the climb-rate limit is 1.5
    v, _ = guard_velocity(np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, -7.5]), limits)
    assert v[2] == pytest.approx(-1.0)  # 1 m/s up allowed (room 2 m)
    v, applied = guard_velocity(np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, -9.2]), limits)
    assert -v[2] == pytest.approx(0.3) and "altitude ceiling" in applied  # room 0.3 m
    v, _ = guard_velocity(np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, -10.5]), limits)
    assert -v[2] == pytest.approx(-1.0)  # 1 m above the margin line: descend at 1 m/s


def test_floor_barrier():
    limits = SafetyLimits(alt_floor_m=1.0, alt_ceiling_m=None, margin_m=0.5)
    v, applied = guard_velocity(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.7]), limits)
    assert v[2] == pytest.approx(0.2) and "altitude floor" in applied
    v, _ = guard_velocity(np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]), limits)
    assert v[2] == pytest.approx(-0.5)  # below floor + margin: climb


def test_circle_fence_limits_only_the_radial_component():
    fence = CircleFence((0.0, 0.0), 10.0)
    limits = SafetyLimits(
        fences=(fence,), max_speed_m_s=5.0, alt_floor_m=None, alt_ceiling_m=None, margin_m=0.5
    )
    at = np.array([9.0, 0.0, -2.0])
    v, applied = guard_velocity(np.array([2.0, 0.0, 0.0]), at, limits)
    assert v[0] == pytest.approx(0.5) and fence.name in applied
    v, applied = guard_velocity(np.array([0.0, 2.0, 0.0]), at, limits)
    assert applied == () and v[1] == pytest.approx(2.0)
    # Outside by 1 m: must head back in at gain x (1 + margin)
    v, _ = guard_velocity(np.array([0.0, 0.0, 0.0]), np.array([11.0, 0.0, -2.0]), limits)
    assert v[0] == pytest.approx(-1.5)


def test_polygon_corner_limits_both_axes():
    limits = SafetyLimits(
        fences=(SQUARE,), max_speed_m_s=5.0, alt_floor_m=None, alt_ceiling_m=None, margin_m=0.5
    )
    v, applied = guard_velocity(np.array([2.0, 2.0, 0.0]), np.array([9.0, 9.0, 0.0]), limits)
    assert v[0] == pytest.approx(0.5) and v[1] == pytest.approx(0.5)
    assert applied == ("square",)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=1, max_size=8),
    st.floats(-8.0, 8.0),
    st.floats(-8.0, 8.0),
)
def test_vehicle_integrating_guarded_velocity_never_leaves_the_fence(cmds, n0, e0):
    """Whatever is commanded, 20 s of guarded flight at 25 Hz stays inside the square."""
    limits = SafetyLimits(
        fences=(SQUARE,), max_speed_m_s=3.0, alt_floor_m=None, alt_ceiling_m=None, margin_m=0.5
    )
    p = np.array([n0, e0, -2.0])
    dt = 0.04
    for k in range(500):
        cmd = np.array([*cmds[k * len(cmds) // 500], 0.0])
        v, _ = guard_velocity(cmd, p, limits)
        p = p + v * dt
        assert SQUARE.contains(p[:2]), f"left the fence at {p} after {k * dt:.2f} s"


def test_non_finite_velocity_becomes_zero():
    v, applied = guard_velocity(np.array([math.nan, 0.0, 0.0]), np.zeros(3), OPEN)
    np.testing.assert_array_equal(v, np.zeros(3))
    assert "non-finite" in applied


def test_position_setpoint_outside_fence_is_projected_inside_by_margin():
    fence = CircleFence((0.0, 0.0), 10.0, "disc")
    limits = SafetyLimits(fences=(fence,), alt_floor_m=1.0, alt_ceiling_m=20.0, margin_m=0.5)
    p, applied = clamp_position(np.array([14.0, 0.0, -30.0]), limits)
    np.testing.assert_allclose(p, [9.5, 0.0, -19.5])
    assert set(applied) == {"altitude ceiling", "disc"}
    res = guard_setpoint(
        PositionSetpoint((14.0, 0.0, -5.0), (1.0, 0.0, 0.0), (0.3, 0.0, 0.0)), np.zeros(3), limits
    )
    assert isinstance(res.setpoint, PositionSetpoint)
    assert res.setpoint.pos_ned_m == pytest.approx((9.5, 0.0, -5.0))
    assert res.setpoint.vel_ned_m_s[0] <= 0.0 + 1e-9  # no feed-forward out through the fence
    assert res.setpoint.acc_ned_m_s2 == (0.0, 0.0, 0.0)


def test_guard_setpoint_keeps_untouched_setpoints_identical():
    limits = SafetyLimits()
    sp = VelocitySetpoint((0.2, 0.0, 0.0), 1.0)
    assert guard_setpoint(sp, np.array([0.0, 0.0, -3.0]), limits).setpoint is sp
    rate = RateSetpoint((0.1, 0.0, 0.0), 0.5)
    assert guard_setpoint(rate, np.zeros(3), limits).setpoint is rate


def test_check_point_names_the_limit():
    limits = SafetyLimits(fences=(SQUARE,), alt_floor_m=0.5, alt_ceiling_m=20.0, margin_m=0.2)
    assert check_point(np.array([0.0, 0.0, -3.0]), limits) is None
    v = check_point(np.array([12.0, 0.0, -3.0]), limits)
    assert v is not None and v.limit == "square" and v.excess_m == pytest.approx(2.2)
    v = check_point(np.array([0.0, 0.0, -25.0]), limits)
    assert v is not None and v.limit == "altitude ceiling" and v.excess_m == pytest.approx(5.0)
    assert check_point(np.array([9.9, 0.0, -3.0]), limits).limit == "square margin"


def test_limits_reject_contradictions():
    with pytest.raises(ValueError, match="max_speed_m_s"):
        SafetyLimits(max_speed_m_s=0.0)
    with pytest.raises(ValueError, match="no room"):
        SafetyLimits(alt_floor_m=10.0, alt_ceiling_m=10.5, margin_m=0.5)
    with pytest.raises(ValueError, match="radius"):
        CircleFence((0.0, 0.0), -1.0)
    with pytest.raises(ValueError, match="3 vertices"):
        PolygonFence(((0.0, 0.0), (1.0, 1.0)))


def test_staleness_thresholds():
    assert telemetry_staleness(0.49).status == "ok"
    assert telemetry_staleness(0.51).status == "brake"
    assert telemetry_staleness(1.01).status == "hold"
    assert telemetry_staleness(math.inf).status == "hold"
    with pytest.raises(ValueError):
        telemetry_staleness(0.1, 1.0, 0.5)
