"""PX4 PositionControlTest.cpp (src/modules/mc_pos_control/PositionControl/), translated case
by case: same parameters (position P 1, velocity P/I/D 20, velocity limits 1 m/s, thrust
0.1..0.9, horizontal margin 0.3, tilt 1 rad, hover 0.5, dt 0.1 s), inputs, expected values
and tolerances, run on sim_bridge.control.position_control.

Version: the trajectory_setpoint form of the file (attitude read back as Euler angles of
q_d, IntegratorWindupWithInvalidSetpoint present); its expectations equal those of the stored
PX4/PX4-Autopilot version 0204327b (the roll_body/pitch_body form) case for case."""

from __future__ import annotations

import math

import pytest
from px4_expect import dcm_z, euler, f32_eq, float_eq, mat_eq

from sim_bridge.control.position_control import (
    ControlStates,
    PositionControl,
    TrajectorySetpoint,
)

NAN = math.nan
MAXIMUM_THRUST = 0.9
HORIZONTAL_THRUST_MARGIN = 0.3


class Basic:
    """PositionControlBasicTest's fixture."""

    def __init__(self) -> None:
        pc = self.pc = PositionControl()
        pc.set_position_gains((1.0, 1.0, 1.0))
        pc.set_velocity_gains((20.0, 20.0, 20.0), (20.0, 20.0, 20.0), (20.0, 20.0, 20.0))
        pc.set_velocity_limits(1.0, 1.0, 1.0)
        pc.set_thrust_limits(0.1, MAXIMUM_THRUST)
        pc.set_horizontal_thrust_margin(HORIZONTAL_THRUST_MARGIN)
        pc.set_tilt_limit(1.0)
        pc.set_hover_thrust(0.5)
        self.input = TrajectorySetpoint()
        self.out = None
        self.att = None

    def run(self) -> bool:
        self.pc.set_input_setpoint(self.input)
        ret = self.pc.update(0.1)
        self.out = self.pc.local_position_setpoint()
        self.att = self.pc.attitude_setpoint()
        return ret


@pytest.fixture
def t() -> Basic:
    return Basic()


def check_direction(t: Basic) -> None:
    thrust = t.out.thrust
    assert thrust[0] > 0.0 and thrust[1] > 0.0 and thrust[2] < 0.0
    bz = dcm_z(t.att.q_d)
    assert bz[0] < 0.0 and bz[1] < 0.0 and bz[2] > 0.0


def test_EmptySetpoint():
    pc = PositionControl()
    out = pc.local_position_setpoint()
    for v in (out.x, out.y, out.z, out.yaw, out.yawspeed, out.vx, out.vy, out.vz):
        assert float_eq(v, 0.0)
    assert mat_eq(out.acceleration, (0, 0, 0)) and mat_eq(out.thrust, (0, 0, 0))
    att = pc.attitude_setpoint()
    phi, theta, psi = euler(att.q_d)
    assert float_eq(phi, 0.0) and float_eq(theta, 0.0) and float_eq(psi, 0.0)
    assert float_eq(att.yaw_sp_move_rate, 0.0)
    assert mat_eq(att.q_d, (1, 0, 0, 0))
    assert mat_eq(att.thrust_body, (0, 0, 0))
    assert att.reset_integral is False


def test_PositionDirection(t):
    t.input.position = [0.1, 0.1, -0.1]
    assert t.run()
    check_direction(t)


def test_VelocityDirection(t):
    t.input.velocity = [0.1, 0.1, -0.1]
    assert t.run()
    check_direction(t)


def test_TiltLimit(t):
    t.input.position = [10.0, 10.0, 0.0]
    assert t.run()
    angle = math.acos(dcm_z(t.att.q_d)[2])
    assert 0.0 < angle <= 1.0
    t.pc.set_tilt_limit(0.5)
    assert t.run()
    angle = math.acos(dcm_z(t.att.q_d)[2])
    assert 0.0 < angle <= 0.50001


def test_VelocityLimit(t):
    t.input.position = [10.0, 10.0, -10.0]
    assert t.run()
    assert math.hypot(t.out.vx, t.out.vy) <= 1.0
    assert abs(t.out.vz) <= 1.0


def test_PositionControlMaxThrustLimit(t):
    t.input.position = [10.0, 10.0, -10.0]  # vertical and horizontal saturation
    t.run()
    thrust = t.out.thrust
    assert float_eq(math.sqrt(sum(c * c for c in thrust)), MAXIMUM_THRUST)
    assert float_eq(thrust[0], HORIZONTAL_THRUST_MARGIN / math.sqrt(2.0))
    assert float_eq(thrust[1], HORIZONTAL_THRUST_MARGIN / math.sqrt(2.0))
    assert float_eq(thrust[2], -math.sqrt(MAXIMUM_THRUST ** 2 - HORIZONTAL_THRUST_MARGIN ** 2))
    assert f32_eq(t.att.thrust_body[0], 0.0) and f32_eq(t.att.thrust_body[1], 0.0)
    assert float_eq(t.att.thrust_body[2], -MAXIMUM_THRUST)
    phi = euler(t.att.q_d)[0]
    assert float_eq(phi, math.asin((HORIZONTAL_THRUST_MARGIN / math.sqrt(2.0)) / MAXIMUM_THRUST))


def test_PositionControlMinThrustLimit(t):
    t.input.position = [10.0, 0.0, 10.0]
    t.run()
    assert float_eq(math.sqrt(sum(c * c for c in t.out.thrust)), 0.1)
    assert float_eq(t.att.thrust_body[2], -0.1)
    phi, theta, _ = euler(t.att.q_d)
    assert float_eq(phi, 0.0)
    assert float_eq(theta, -1.0)


def test_FailsafeInput(t):
    t.input.acceleration[0] = t.input.acceleration[1] = 0.0
    t.input.velocity[2] = 0.1
    assert t.run()
    assert float_eq(t.att.thrust_body[0], 0.0) and float_eq(t.att.thrust_body[1], 0.0)
    assert -0.5 < t.out.thrust[2] < -0.1
    assert -0.5 < t.att.thrust_body[2] <= -0.1


def test_IdleThrustInput(t):
    t.input.acceleration = [0.0, 0.0, 100.0]  # far downwards: no thrust beyond the minimum
    assert t.run()
    assert float_eq(t.out.thrust[0], 0.0) and float_eq(t.out.thrust[1], 0.0)
    assert float_eq(t.out.thrust[2], -0.1)


def test_InputCombinationsPosition(t):
    t.input.position = [0.1, 0.2, 0.3]
    assert t.run()
    assert float_eq(t.out.x, 0.1) and float_eq(t.out.y, 0.2) and float_eq(t.out.z, 0.3)
    for v in (t.out.vx, t.out.vy, t.out.vz, *t.out.thrust):
        assert not math.isnan(v)


def test_InputCombinationsPositionVelocity(t):
    t.input.velocity[0] = 0.1
    t.input.velocity[1] = 0.2
    t.input.position[2] = 0.3  # altitude
    assert t.run()
    assert math.isnan(t.out.x) and math.isnan(t.out.y)
    assert float_eq(t.out.z, 0.3)
    assert float_eq(t.out.vx, 0.1) and float_eq(t.out.vy, 0.2)
    for v in (t.out.vz, *t.out.thrust):
        assert not math.isnan(v)


def test_SetpointValiditySimple(t):
    assert not t.run()
    t.input.position[0] = 0.1
    assert not t.run()
    t.input.position[1] = 0.2
    assert not t.run()
    t.input.acceleration[2] = 0.3
    assert t.run()


def test_SetpointValidityAllCombinations(t):
    # every combination of set / unset (NaN) position, velocity, acceleration on x, y, z
    slots = [("position", 0), ("velocity", 0), ("acceleration", 0),
             ("position", 1), ("velocity", 1), ("acceleration", 1),
             ("position", 2), ("velocity", 2), ("acceleration", 2)]
    wrong = []
    for combination in range(512):
        t.input = TrajectorySetpoint()
        for j, (kind, axis) in enumerate(slots):
            if combination & (1 << j):
                # arbitrary finite values, some clearly beyond the limits
                getattr(t.input, kind)[axis] = float(combination) / float(j + 1)
        has_x = (combination & 7) != 0
        has_y = ((combination >> 3) & 7) != 0
        has_z = ((combination >> 6) & 7) != 0
        xy_pairs = (combination & 7) == ((combination >> 3) & 7)
        if t.run() != (has_x and has_y and has_z and xy_pairs):
            wrong.append(combination)
    assert wrong == []


def test_InvalidState(t):
    t.input.position = [0.1, 0.2, 0.3]
    states = ControlStates()
    states.position[0] = NAN
    t.pc.set_state(states)
    assert not t.run()
    states.velocity[0] = NAN
    t.pc.set_state(states)
    assert not t.run()
    states.position[0] = 0.0
    t.pc.set_state(states)
    assert not t.run()
    states.velocity[0] = 0.0
    states.acceleration[1] = NAN
    t.pc.set_state(states)
    assert not t.run()


def test_UpdateHoverThrust(t):
    hover = 0.6
    t.pc.set_hover_thrust(hover)
    t.input.velocity = [0.0, 0.0, -0.0]
    assert t.run()
    assert f32_eq(t.out.thrust[2], -hover)  # zero velocity change: hover thrust
    t.pc.update_hover_thrust(0.7)
    assert t.run()
    # the integral moved with the hover thrust: the output did not jump
    assert f32_eq(t.out.thrust[2], -hover)


def test_IntegratorWindupWithInvalidSetpoint(t):
    t.input.position[0] = 0.1
    t.input.position[1] = 0.2  # z stays unset: invalid
    assert not t.run()
    t.input = TrajectorySetpoint()
    t.input.velocity = [0.0, 0.0, 0.0]
    assert t.run()
    phi, theta, _ = euler(t.att.q_d)  # nothing wound up during the invalid run
    assert float_eq(phi, 0.0) and float_eq(theta, 0.0)
