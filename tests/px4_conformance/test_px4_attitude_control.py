"""PX4 AttitudeControlTest.cpp (src/modules/mc_att_control/AttitudeControl/), translated case
by case (gains, rate limits, reference-model frequency 10 Hz, 250 Hz setpoints, 500 settling
steps, expected values and tolerances), run on sim_bridge.control.attitude_control.

Version: PX4/PX4-Autopilot commit 0971c7e4 as stored (the form with the attitude reference
model and feed-forward; 18 cases). Whether release/1.17 already carries the reference model
could not be established from the stored history; the cascade keeps it off (see
docs/px4-conformance.md)."""

from __future__ import annotations

import math

import pytest
from px4_expect import euler, f32, mat_eq, near

from sim_bridge.control.attitude_control import AttitudeControl, qexp, qmul

K_DT = 0.004  # 250 Hz setpoints
K_SETTLE_STEPS = 500
IDENTITY = (1.0, 0.0, 0.0, 0.0)
FLOAT_RESOLUTION = 1.1920929e-07  # FLT_EPSILON
STALL_RATE = 1e-9  # [rad/s]


def normalize(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


def canonical(q):
    """PX4's Quaternion::canonical: the sign making the first component beyond float
    epsilon positive."""
    for c in q:
        if abs(c) > FLOAT_RESOLUTION:
            return q if c > 0 else tuple(-v for v in q)
    return q


def norm(v):
    return math.sqrt(sum(c * c for c in v))


def test_AllZeroCase():
    assert mat_eq(AttitudeControl().update(IDENTITY), (0, 0, 0))


QARRAY = [
    (1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0),
    (0.698, 0.024, -0.681, -0.220), (-0.820, -0.313, 0.225, -0.423),
    (0.599, -0.172, 0.755, -0.204), (0.216, -0.662, 0.290, -0.656),
]


def test_AttitudeControlConvergence():
    failures = []
    for i, qi in enumerate(QARRAY):
        for j, qj in enumerate(QARRAY):
            ac = AttitudeControl()
            ac.set_proportional_gain((0.5, 0.6, 0.3), 0.4)
            ac.set_rate_limit((100.0, 100.0, 100.0))
            state, goal = normalize(qi), normalize(qj)
            ac.set_attitude_setpoint(goal, 0.0)
            rate = (1000.0, 1000.0, 1000.0)
            k = 100
            while k > 0:
                # the harness' state and rate are PX4 Quatf / Vector3f (single precision)
                new = tuple(f32(c) for c in ac.update(state))
                state = tuple(f32(c) for c in qmul(state, qexp(new)))
                state = tuple(-c for c in state)  # antipodal states: no unwinding
                # PX4's float controller stops decreasing once its error quaternion is at
                # single-precision resolution; our double one keeps shrinking far below it,
                # so a rate below STALL_RATE (an attitude error well under FLT_EPSILON at
                # these gains) counts as that same stall
                if norm(new) >= norm(rate) or norm(new) < STALL_RATE:
                    break
                rate = new
                k -= 1
            if not (mat_eq(canonical(state), canonical(goal)) and k > 0):
                failures.append((i, j))
    assert failures == []


def test_YawWeightScaling():
    ac = AttitudeControl()
    yaw_gain, yaw_sp = 2.8, 0.1
    pure_yaw = (math.cos(yaw_sp / 2), 0.0, 0.0, math.sin(yaw_sp / 2))
    ac.set_proportional_gain((6.5, 6.5, yaw_gain), 0.4)
    ac.set_rate_limit((1000.0, 1000.0, 1000.0))
    ac.set_attitude_setpoint(pure_yaw, 0.0)
    rate = ac.update(IDENTITY)
    assert mat_eq(rate[:2], (0.0, 0.0))  # no roll/pitch actuation
    assert near(rate[2], yaw_sp * yaw_gain, 1e-4)  # error times gain in yaw
    ac.set_proportional_gain((6.5, 6.5, yaw_gain), 0.0)  # zero yaw weight
    rate = ac.update(IDENTITY)
    assert mat_eq(rate, (0, 0, 0))  # no actuation, no NaN


@pytest.fixture
def ff() -> AttitudeControl:
    ac = AttitudeControl()
    ac.set_proportional_gain((6.5, 6.5, 2.8), 0.4)
    ac.set_rate_limit((10.0, 10.0, 10.0))
    ac.set_ref_model_frequency(10.0)
    return ac


def ramp(ac, body_rate, yawspeed_sp, steps=K_SETTLE_STEPS):
    """Constant-rate ramp about a body axis; the first call resets the model (dt < 0)."""
    q_d = IDENTITY
    for i in range(steps):
        q_d = qmul(q_d, qexp(tuple(c * K_DT for c in body_rate)))
        ac.set_attitude_setpoint(q_d, yawspeed_sp, -1.0 if i == 0 else K_DT)
    return q_d


def at_reference(ac):
    return ac.update(ac.reference_attitude)


def expect_rates(r, want, tol=1e-3):
    assert all(near(r[i], want[i], tol) for i in range(3)), (r, want)


def test_ConstantSetpointGivesNoFeedforward(ff):
    q_d = qexp((0.1, 0.0, 0.0))
    for i in range(K_SETTLE_STEPS):
        ff.set_attitude_setpoint(q_d, 0.0, -1.0 if i == 0 else K_DT)
    assert near(norm(ff.update(q_d)), 0.0, 1e-3)


def test_RollRampProducesRollFeedforward(ff):
    ramp(ff, (0.5, 0.0, 0.0), 0.0)
    expect_rates(at_reference(ff), (0.5, 0.0, 0.0))


def test_PitchRampProducesPitchFeedforward(ff):
    ramp(ff, (0.0, 0.5, 0.0), 0.0)
    expect_rates(at_reference(ff), (0.0, 0.5, 0.0))


def test_HighRateRampStillExact(ff):
    ramp(ff, (0.0, 1.5708, 0.0), 0.0)
    expect_rates(at_reference(ff), (0.0, 1.5708, 0.0))


def test_YawRampOnlyAnalyticalFeedforwardContributes(ff):
    ramp(ff, (0.0, 0.0, 0.5), 0.5)
    expect_rates(at_reference(ff), (0.0, 0.0, 0.5))


def yaw_while_tilted(ac, tilt, heading_rate, yawspeed_sp):
    q_pitch = qexp((0.0, tilt, 0.0))
    for i in range(K_SETTLE_STEPS):
        q_d = qmul(qexp((0.0, 0.0, heading_rate * K_DT * i)), q_pitch)
        ac.set_attitude_setpoint(q_d, yawspeed_sp, -1.0 if i == 0 else K_DT)


def test_TiltedYawDoesNotDoubleCount(ff):
    tilt, yaw_rate = 0.5, 0.5
    yaw_while_tilted(ff, tilt, yaw_rate, yaw_rate)
    expect_rates(at_reference(ff), (-math.sin(tilt) * yaw_rate, 0.0, math.cos(tilt) * yaw_rate))


def test_FeedForwardDisabledSuppressesContribution(ff):
    ramp(ff, (0.5, 0.0, 0.0), 0.0)
    ff.set_feed_forward_gain(0.0)
    assert near(norm(at_reference(ff)), 0.0, 1e-3)
    ff.set_feed_forward_gain(1.0)  # the model was preserved
    expect_rates(at_reference(ff), (0.5, 0.0, 0.0))


def test_UnlockedYawDoesNotFeedBackSlavedHeading(ff):
    ramp(ff, (0.0, 0.0, 0.8), 0.05)
    r = at_reference(ff)
    assert near(r[2], 0.05, 1e-3) and abs(r[2]) < 0.2
    assert near(r[0], 0.0, 1e-3) and near(r[1], 0.0, 1e-3)


def test_UnlockedHeadingDoesNotWindUpWhenVehicleCannotYaw(ff):
    for i in range(4 * K_SETTLE_STEPS):
        ff.set_attitude_setpoint(IDENTITY, 0.2, -1.0 if i == 0 else K_DT)
    expect_rates(ff.update(IDENTITY), (0.0, 0.0, 0.2))
    assert near(euler(ff.reference_attitude)[2], 0.0, 1e-3)


def test_UnlockedHeadingReferenceTracksSetpoint(ff):
    q_d = ramp(ff, (0.0, 0.0, 0.8), 0.05)
    assert near(euler(ff.reference_attitude)[2], euler(q_d)[2], 2.0 * 0.8 * K_DT)


def test_LockedYawRampStillFeedsForward(ff):
    ramp(ff, (0.0, 0.0, 0.5), 0.0)
    expect_rates(at_reference(ff), (0.0, 0.0, 0.5))


def test_TiltedUnlockedYawUsesCommandedRateOnly(ff):
    tilt, commanded = 0.5, 0.05
    yaw_while_tilted(ff, tilt, 0.8, commanded)
    expect_rates(at_reference(ff),
                 (-math.sin(tilt) * commanded, 0.0, math.cos(tilt) * commanded))


def test_CommandedYawRateFedForwardWhenFFDisabled(ff):
    ramp(ff, (0.0, 0.0, 0.8), 0.05)
    ff.set_feed_forward_gain(0.0)
    expect_rates(at_reference(ff), (0.0, 0.0, 0.05))


def test_FractionalGainDoesNotWeakenCommandedYaw(ff):
    ff.set_feed_forward_gain(0.1)
    ramp(ff, (0.0, 0.0, 0.8), 0.05)
    expect_rates(at_reference(ff), (0.0, 0.0, 0.05))


def test_FractionalGainScalesAnticipation(ff):
    ff.set_feed_forward_gain(0.1)
    ramp(ff, (0.5, 0.0, 0.0), 0.0)
    expect_rates(at_reference(ff), (0.05, 0.0, 0.0))
