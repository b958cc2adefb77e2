"""PX4 rate_control_test.cpp (src/lib/rate_control/), translated: run on
sim_bridge.control.rate_control. Version: PX4/PX4-Autopilot commit 1bbd1168 as stored (one case)."""

from __future__ import annotations

from px4_expect import mat_eq

from sim_bridge.control.rate_control import RateControl


def test_AllZeroCase():
    torque = RateControl().update((0, 0, 0), (0, 0, 0), (0, 0, 0), 0.0, False)
    assert mat_eq(torque, (0, 0, 0))
