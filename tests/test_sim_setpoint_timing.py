"""When a setpoint takes effect in SimCore: thrust + moment, rate and attitude setpoints at
the next physics step after set_setpoint, whatever the phase within the 10 ms outer-loop
period; velocity and position setpoints at the next outer-loop tick (as PX4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from airframe.spec import GRAVITY_M_S2, load_vehicle_spec
from contract.frames import quat_from_euler
from contract.setpoints import (
    AttitudeSetpoint,
    RateSetpoint,
    Setpoint,
    ThrustMomentSetpoint,
    VelocitySetpoint,
)
from sim_bridge.control.flight_tasks import Takeoff
from sim_bridge.core import SimCore

SPEC = load_vehicle_spec("custom_hexa")
WEIGHT_N = SPEC.mass_kg * GRAVITY_M_S2
PHASES = [0, 1, 2, 3]  # physics steps since the last outer-loop tick (4 per 10 ms at 400 Hz)


def hovering(first: Setpoint, seed: int = 0) -> SimCore:
    """custom_hexa taken off to 1.5 m, then flying `first` for 0.3 s."""
    core = SimCore("custom_hexa", seed=seed)
    core.arm()
    core.set_task(Takeoff(alt_m=1.5))
    for _ in range(200):
        core.step(40)
        if core.task.done:
            break
    assert core.task.done, "takeoff did not complete"
    core.set_task(None)
    core.set_setpoint(first)
    core.step(round(0.3 * core.physics_hz))
    return core


def to_phase(core: SimCore, phase: int) -> None:
    """Step until `phase` physics steps have passed since the last outer-loop tick."""
    od = round(core.outer_dt_s / core.dt_s)
    core.step((phase - round(core.t_s / core.dt_s)) % od)


def twins(first: Setpoint, phase: int) -> tuple[SimCore, SimCore]:
    """Two identical vehicles (same seed, same commands) at the same phase."""
    a, b = hovering(first), hovering(first)
    to_phase(a, phase)
    to_phase(b, phase)
    assert np.array_equal(a.truth.pos_ned_m, b.truth.pos_ned_m)
    assert np.array_equal(a.rotor_thrusts_n, b.rotor_thrusts_n)
    return a, b


def lagged_thrusts(
    core: SimCore, speeds_before_rad_s: np.ndarray, axial: float, cmd_n: np.ndarray
) -> np.ndarray:
    """Rotor thrusts one physics step after `cmd_n` was commanded from rotor speeds
    `speeds_before_rad_s` (the first-order rotor-speed lag of sim_bridge.jsbsim_model,
    thrust = axial x c_f w^2 with Gazebo's axial factor of that step)."""
    spec = core.spec
    ct = spec.thrust_coeff_n_s2
    out = []
    for w0, c in zip(speeds_before_rad_s, cmd_n, strict=True):
        wc = math.sqrt(c / ct)
        tau = spec.tau_up_s if wc > w0 else spec.tau_down_s
        w = w0 + (wc - w0) * (1.0 - math.exp(-core.dt_s / tau))
        out.append(axial * ct * w * w)
    return np.array(out)


@pytest.mark.parametrize("phase", PHASES)
def test_thrust_moment_step_reaches_the_rotors_at_the_next_physics_step(phase):
    """A roll-moment step set anywhere in the outer period is in the rotor commands of the
    very next physics step; the rotor thrusts then follow the motor lag alone (about 4
    motor time constants to 98 %), so (f, M) tracking has no extra outer-period delay."""
    core = hovering(ThrustMomentSetpoint(WEIGHT_N, (0.0, 0.0, 0.0)))
    to_phase(core, phase)
    before = core.rotor_thrusts_n
    speeds_before, axial = core.rotor_speeds_rad_s, core.axial_thrust_factor
    moment_nm = (0.02, 0.0, 0.0)
    core.set_setpoint(ThrustMomentSetpoint(WEIGHT_N, moment_nm))
    want = np.array(core.mixer.mix_physical(WEIGHT_N, *moment_nm).thrusts_n)
    assert not np.allclose(want, core.rotor_commands_n, atol=1e-4)  # a real step
    core.step(1)
    assert np.allclose(core.rotor_commands_n, want, rtol=0.0, atol=1e-12)
    lagged = lagged_thrusts(core, speeds_before, axial, want)
    assert np.allclose(core.rotor_thrusts_n, lagged, rtol=1e-9)
    m0 = core.mixer.wrench(before)[1]
    m1 = core.mixer.wrench(core.rotor_thrusts_n)[1]
    assert m1 - m0 > 0.05 * moment_nm[0]  # already moving after one 2.5 ms step
    settle_s = 4.0 * max(core.spec.tau_up_s, core.spec.tau_down_s)
    core.step(math.ceil(settle_s / core.dt_s))
    assert core.mixer.wrench(core.rotor_thrusts_n)[1] == pytest.approx(moment_nm[0], rel=0.03)


@pytest.mark.parametrize("phase", PHASES)
def test_rate_step_drives_the_next_physics_step(phase):
    """A yaw-rate step: the next step's rate loop (P on the new error) commands the yaw
    moment P x 1 rad/s more than the twin that kept the old setpoint."""
    a, b = twins(RateSetpoint((0.0, 0.0, 0.0), SPEC.hover_thrust_norm), phase)
    a.set_setpoint(RateSetpoint((0.0, 0.0, 1.0), SPEC.hover_thrust_norm))
    a.step(1)
    b.step(1)
    yaw_a = a.mixer.wrench(a.rotor_commands_n)[3]
    yaw_b = b.mixer.wrench(b.rotor_commands_n)[3]
    want = a.cascade.gains.rate_p[2] * 1.0 * a.mixer.torque_scale_nm[2]
    assert yaw_a - yaw_b == pytest.approx(want, rel=1e-6)


@pytest.mark.parametrize("phase", PHASES)
def test_attitude_step_drives_the_next_physics_step(phase):
    """A 10 deg roll setpoint: the next step already commands a positive roll moment
    (attitude law run at once, then the rate loop), the twin does not."""
    level = AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), SPEC.hover_thrust_norm)
    a, b = twins(level, phase)
    a.set_setpoint(
        AttitudeSetpoint(quat_from_euler(math.radians(10.0), 0.0, 0.0), SPEC.hover_thrust_norm)
    )
    a.step(1)
    b.step(1)
    roll_a = a.mixer.wrench(a.rotor_commands_n)[1]
    roll_b = b.mixer.wrench(b.rotor_commands_n)[1]
    g = a.cascade.gains
    # attitude P on 10 deg of roll -> rate setpoint (within MC_ROLLRATE_MAX) -> rate P
    rate_sp = min(g.att_p[0] * math.radians(10.0), g.rate_max[0])
    want = g.rate_p[0] * rate_sp * a.mixer.torque_scale_nm[0]
    assert roll_a - roll_b == pytest.approx(want, rel=0.05)


def test_velocity_setpoint_waits_for_the_outer_loop_tick():
    core = hovering(VelocitySetpoint((0.0, 0.0, 0.0)))
    to_phase(core, 1)
    before = core.velocity_setpoint_ned_m_s
    core.set_setpoint(VelocitySetpoint((1.0, 0.0, 0.0)))
    core.step(1)
    assert core.velocity_setpoint_ned_m_s == before  # still the old one mid-period
    to_phase(core, 0)  # the tick ran
    assert core.velocity_setpoint_ned_m_s[0] > before[0] + 0.05
