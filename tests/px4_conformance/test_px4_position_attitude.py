"""PX4 PositionAttitudeTest.cpp (src/modules/mc_pos_control/PositionControl/), translated:
thrust (1, 1, -0.5) at yaw 0 -> ControlMath attitude -> AttitudeControl (gains 1, rate limit
100) from level; PX4 expects symmetric roll/pitch rates and no yaw rate.
Version: PX4/PX4-Autopilot commit 612de1e0 as stored (one case)."""

from __future__ import annotations

import pytest
from px4_expect import float_eq

from sim_bridge.control.attitude_control import AttitudeControl
from sim_bridge.control.control_math import thrust_to_attitude

SKIP_REASON = (
    "not built by PX4 (no stored CMakeLists adds it as a gtest) and sets the gains without "
    "the yaw weight the stored AttitudeControlTest passes; with "
    "PX4's heading-aligned thrustToAttitude (pinned by PositionControlMaxThrustLimit) the "
    "yaw rate is 0 only at yaw weight 0 (weight 1: rates 0.607, -0.982, 0.375)")


@pytest.mark.skip(reason=SKIP_REASON)
def test_NavigationYawInfluence():
    q_d, _ = thrust_to_attitude((1.0, 1.0, -0.5), 0.0)
    ac = AttitudeControl()
    ac.set_proportional_gain((1.0, 1.0, 1.0), 1.0)
    ac.set_rate_limit((100.0, 100.0, 100.0))
    ac.set_attitude_setpoint(q_d, 0.0)
    r = ac.update((1.0, 0.0, 0.0, 0.0))
    assert r[0] > 0.0 and r[1] < 0.0
    assert float_eq(abs(r[0]), abs(r[1]))
    assert float_eq(r[2], 0.0)
