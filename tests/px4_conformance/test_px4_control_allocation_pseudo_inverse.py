"""PX4 ControlAllocationPseudoInverseTest.cpp (src/modules/control_allocator/
ControlAllocation/), translated: a zero 6 x 16 effectiveness matrix and a zero setpoint give
zero actuators and zero allocated control; run on sim_bridge.control.allocation. Version:
PX4/PX4-Autopilot commit 17946d22 as stored (one case)."""

from __future__ import annotations

import numpy as np
from px4_expect import mat_eq

from sim_bridge.control.allocation import ControlAllocationPseudoInverse


def test_AllZeroCase():
    method = ControlAllocationPseudoInverse()
    method.set_effectiveness_matrix(np.zeros((6, 16)))
    method.set_control_setpoint(np.zeros(6))
    method.allocate()
    assert mat_eq(method.actuator_sp, np.zeros(16))
    assert mat_eq(method.allocated_control, np.zeros(6))
