"""PX4 ControlAllocationSequentialDesaturationTest.cpp (src/modules/control_allocator/
ControlAllocation/), translated case by case: PX4's "standard" quad (rotors at (+-1, +-1),
axis -z, thrust coefficient 1, moment ratio +-0.05) in a 16-actuator effectiveness matrix
without normalisation, airmode disabled (PX4's default), thrust reduction on or off, same
setpoints and expected actuator values within PX4's 1e-4; run on sim_bridge.control.allocation.
Version: PX4/PX4-Autopilot commit 43d22773 as stored (14 cases)."""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.control.allocation import (
    MINIMUM_YAW_MARGIN,
    PITCH,
    ROLL,
    THRUST_Z,
    YAW,
    ControlAllocationSequentialDesaturation,
    rotor_effectiveness,
)

NUM_ACTUATORS = 16
TOLERANCE = 1e-4


def quad_effectiveness() -> np.ndarray:
    positions = [(1.0, 1.0, 0.0), (-1.0, -1.0, 0.0), (1.0, -1.0, 0.0), (-1.0, 1.0, 0.0)]
    axes = [(0.0, 0.0, -1.0)] * 4
    return rotor_effectiveness(positions, axes, [1.0] * 4, [0.05, 0.05, -0.05, -0.05],
                               NUM_ACTUATORS)


def allocate(roll=0.0, pitch=0.0, yaw=0.0, thrust_z=0.0, disable_thrust_reduction=False):
    a = ControlAllocationSequentialDesaturation(
        disable_thrust_reduction=disable_thrust_reduction)
    a.set_effectiveness_matrix(quad_effectiveness())
    sp = np.zeros(6)
    sp[ROLL], sp[PITCH], sp[YAW], sp[THRUST_Z] = roll, pitch, yaw, thrust_z
    a.set_control_setpoint(sp)
    a.allocate()  # MC_AIRMODE not set: disabled
    return a.actuator_sp


def expect(actuators, first_four):
    want = list(first_four) + [0.0] * (NUM_ACTUATORS - 4)
    assert np.all(np.abs(np.asarray(actuators) - want) <= TOLERANCE), (actuators[:4], want[:4])


def test_AirmodeDisabledOnlyYaw():
    expect(allocate(yaw=1.0), [0.0] * 4)


def test_AirmodeDisabledThrustZ():
    total = -0.75
    expect(allocate(thrust_z=total), [-total / 4] * 4)


def test_AirmodeDisabledThrustAndYaw():
    total, yaw = -0.75, 0.02
    diff = yaw * 5  # from the effectiveness matrix
    hi, lo = -total / 4 + diff, -total / 4 - diff
    expect(allocate(yaw=yaw, thrust_z=total), [hi, hi, lo, lo])


def test_AirmodeDisabledThrustAndSaturatedYaw():
    total = -0.75
    per = -total / 2  # at full yaw two motors carry all the thrust
    expect(allocate(yaw=0.25, thrust_z=total), [per, per, 0.0, 0.0])


def test_AirmodeDisabledThrustAndPitch():
    total, pitch = -0.75, 0.1
    hi, lo = -total / 4 + pitch / 4, -total / 4 - pitch / 4
    expect(allocate(pitch=pitch, thrust_z=total), [hi, lo, hi, lo])


def test_AirmodeDisabledReducedThrustAndYaw():
    desired = 0.8
    yaw_diff = 1.0 + MINIMUM_YAW_MARGIN - desired
    hi = desired + yaw_diff - MINIMUM_YAW_MARGIN
    lo = desired - yaw_diff - MINIMUM_YAW_MARGIN
    expect(allocate(yaw=1.0, thrust_z=-desired * 4), [hi, hi, lo, lo])


def test_AirmodeDisabledReducedThrustAndPitch():
    total, pitch = -0.75 * 4, 2.0
    overage = -total / 4 + pitch / 4 - 1
    assert overage > 0
    hi = -total / 4 + pitch / 4 - overage
    lo = -total / 4 - pitch / 4 - overage
    expect(allocate(pitch=pitch, thrust_z=total), [hi, lo, hi, lo])


DESIRED = 0.8
LEFTOVER = 1.0 - DESIRED


def test_AirmodeDisabledThrustReductionDisabledPitch():
    lo = DESIRED - LEFTOVER
    expect(allocate(pitch=2.0, thrust_z=-DESIRED * 4, disable_thrust_reduction=True),
           [1.0, lo, 1.0, lo])


def test_AirmodeDisabledThrustReductionDisabledYaw():
    lo = DESIRED - LEFTOVER
    expect(allocate(yaw=2.0, thrust_z=-DESIRED * 4, disable_thrust_reduction=True),
           [1.0, 1.0, lo, lo])


def test_AirmodeDisabledThrustReductionDisabledRollAndYaw():
    lo = DESIRED - LEFTOVER  # roll takes priority: only roll is applied
    expect(allocate(roll=10.0, yaw=2.0, thrust_z=-DESIRED * 4,
                    disable_thrust_reduction=True), [lo, 1.0, 1.0, lo])


def test_AirmodeDisabledThrustReductionDisabledRollAndYaw2():
    roll_act = 0.12
    yaw_left = 1.0 - DESIRED - roll_act
    expect(allocate(roll=roll_act * 4, yaw=2.0, thrust_z=-DESIRED * 4,
                    disable_thrust_reduction=True),
           [DESIRED - roll_act + yaw_left, 1.0, 1.0 - 2 * yaw_left,
            DESIRED - roll_act - yaw_left])


def test_AirmodeDisabledThrustReductionDisabledRollAndPitch():
    r, p = 0.05, 0.07
    expect(allocate(roll=r * 4, pitch=p * 4, thrust_z=-DESIRED * 4,
                    disable_thrust_reduction=True),
           [DESIRED - r + p, DESIRED + r - p, DESIRED + r + p, DESIRED - r - p])


def test_AirmodeDisabledThrustReductionDisabledRollPitchAndYaw():
    r, p = 0.05, 0.07
    y = 1.0 - DESIRED - abs(r - p)  # the smallest leftover of motors 1 and 2
    expect(allocate(roll=r * 4, pitch=p * 4, yaw=2.0, thrust_z=-DESIRED * 4,
                    disable_thrust_reduction=True),
           [DESIRED - r + p + y, DESIRED + r - p + y, DESIRED + r + p - y,
            DESIRED - r - p - y])


def test_AirmodeDisabledThrustReductionDisabledRollPitchAndYaw2():
    r, p = 0.15, 0.15
    roll_correction = DESIRED + r + p - 1.0
    r_adj = r - roll_correction
    room = 1.0 - DESIRED - abs(r_adj - p)
    expect(allocate(roll=r * 4, pitch=p * 4, yaw=2.0, thrust_z=-DESIRED * 4,
                    disable_thrust_reduction=True),
           [DESIRED - r_adj + p + room, DESIRED + r_adj - p + room,
            DESIRED + r_adj + p - room, DESIRED - r_adj - p - room])


@pytest.mark.parametrize("airmode", [1, 2])
def test_airmode_keeps_actuators_in_range(airmode):
    """(ours, not PX4's) airmode 1/2 stay within [0, 1] and give roll at zero thrust."""
    a = ControlAllocationSequentialDesaturation(airmode=airmode)
    a.set_effectiveness_matrix(quad_effectiveness())
    a.set_control_setpoint([0.4, 0.0, 0.0, 0.0, 0.0, 0.0])
    a.allocate()
    u = a.actuator_sp
    assert np.all(u >= 0.0) and np.all(u <= 1.0)
    assert a.allocated_control[ROLL] == pytest.approx(0.4, abs=1e-6)
