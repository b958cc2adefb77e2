"""The simulator's per-step fast paths give the same bits as the plain reference code.

Issue 17 sped up the closed loop without changing a flight result: the six-rotor unsaturated
mix (`HexaMixer.mix_unsaturated`) and the fused rate loop (`Cascade.update_rates`) do the
same floating-point operations in the same order as `HexaMixer.mix_axes` and
`Cascade.update_rates_reference`, so they are compared for exact equality on random inputs
(saturating ones included, where the fast path must hand over to the desaturation). A short
closed-loop flight (takeoff, velocity, a saturating rate and thrust + moment burst, a position
setpoint, in turbulence with estimate noise) is pinned to the numbers the code before the
speed-up produced, re-measured only where the control itself changed (issue 14's hover-thrust
estimator). The pins hold to the last bits on the machine that measured them; on another CPU
the same commit differs by float noise (libraries pick CPU-specific code paths), amplified by
6 s of turbulent flight: PINNED_TOL says how much.
"""

from __future__ import annotations

import math
import random

import pytest

from airframe.params import load_vehicle_params
from airframe.spec import load_vehicle_spec
from contract.frames import quat_from_euler, quat_normalize
from contract.setpoints import (
    PositionSetpoint,
    RateSetpoint,
    ThrustMomentSetpoint,
    VelocitySetpoint,
)
from sim_bridge.control.cascade import Cascade
from sim_bridge.control.flight_tasks import Takeoff
from sim_bridge.control.mixer import HexaMixer
from sim_bridge.core import SimCore
from sim_bridge.jsbsim_model import unit_quat_from_euler
from sim_bridge.world import DrydenTurbulence, EstimationModel, World

VEHICLES = ("custom_hexa", "typhoon_h480")


def _cascade(vehicle: str) -> Cascade:
    spec = load_vehicle_spec(vehicle)
    return Cascade(HexaMixer.from_spec(spec), load_vehicle_params(vehicle),
                   spec.hover_thrust_norm)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_unsaturated_mix_is_the_reference_mix_bit_for_bit(vehicle):
    mixer = HexaMixer.from_spec(load_vehicle_spec(vehicle))
    rng = random.Random(17)
    fast = 0
    for i in range(2000):
        # small torques mostly (the common, unsaturated case), large ones a quarter of the time
        span = 0.05 if i % 4 else 1.5
        args = (rng.uniform(-span, span), rng.uniform(-span, span), rng.uniform(-span, span),
                rng.uniform(0.0, 1.0))
        ref_thrusts, ref_delivered = mixer.mix_axes(*args)
        got = mixer.mix_unsaturated(*args)
        if got is None:
            # handed over only when the plain allocation leaves [0, 1] (before or after yaw)
            roll, pitch, yaw, thrust = args
            u_rp = [thrust * c + (roll * r + pitch * p) for c, r, p in
                    zip(mixer._col_t, mixer._col_r, mixer._col_p, strict=True)]
            u = [a + yaw * y for a, y in zip(u_rp, mixer._col_y, strict=True)]
            assert min(u_rp + u) < 1e-12 or max(u_rp + u) > 1.0 - 1e-12
            continue
        fast += 1
        assert got == ref_thrusts
        assert ref_delivered == (args[3], args[0], args[1], args[2])
    assert 1000 < fast < 1800  # both paths exercised


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_fused_rate_loop_is_the_reference_bit_for_bit(vehicle):
    fast, ref = _cascade(vehicle), _cascade(vehicle)
    rng = random.Random(3)
    dt = 1.0 / 400.0
    rates = (0.0, 0.0, 0.0)
    saturated = 0
    for i in range(1200):
        # body rates a mean-reverting random walk; every third block of 100 steps large
        # setpoints drive the mixer to saturation, and the integrators with it
        rates = tuple(0.98 * r + rng.gauss(0.0, 0.002) for r in rates)
        big = 3.0 if (i // 100) % 3 == 2 else 0.1
        sp = tuple(rng.uniform(-big, big) for _ in range(3))
        thrust = rng.uniform(0.3, 0.7)
        landed = rng.random() < 0.05
        a = fast.update_rates(dt, rates, sp, thrust, landed)
        b = ref.update_rates_reference(dt, rates, sp, thrust, landed)
        assert a == b
        assert fast.rate_int == ref.rate_int
        assert fast._sat_pos == ref._sat_pos and fast._sat_neg == ref._sat_neg
        assert fast._ang_acc == ref._ang_acc
        saturated += any(ref._sat_pos) or any(ref._sat_neg)
    assert 100 < saturated < 1000  # both paths exercised


def test_unit_quaternion_from_euler_is_the_two_step_conversion():
    rng = random.Random(5)
    for _ in range(2000):
        e = (rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5),
             rng.uniform(-math.pi, math.pi))
        assert unit_quat_from_euler(*e) == quat_normalize(quat_from_euler(*e))


# Measured on the code before the issue-17 speed-up (commit aea4463), `mixed_setpoint_flight()`, and
# re-measured when the control changed (not the speed-up): issue 14's PX4 hover-thrust
# estimator (Kalman filter, taken when valid, PX4's integrator shift) replaced the low-pass one.
PINNED = {
    "t_s": 6.05,
    "pos_ned_m": [3.3452025385620896, -3.898282386774843, -2.0846031769394875],
    "vel_ned_m_s": [1.2900066735858322, -2.082075667410331, -0.266235023920859],
    "q_wxyz": [0.9180881564611638, 0.32663018217301704, 0.1035194505774025,
               0.19927514750092684],
    "omega_frd_rad_s": [0.3689198961430242, -0.0007176443744096682, -0.2734776673135676],
    "rotor_thrusts_n": [2.580159823045932, 2.953168326768814, 2.5449273311202045,
                        2.990467899673222, 2.973349697332986, 2.559731322164053],
    "estimate_pos_ned_m": [3.3364289172477597, -3.9024532741562643, -2.102247994546568],
    "rate_int": [-0.004561588429287157, 0.004685737695627247, -0.004297339287962107],
    "vel_int": [-0.2143694512523046, 0.7243922085764245, 0.12306831042476855],
    "hover_thrust_estimate": 0.21382519270456127,
}
PINNED_TOL = 1e-6
"""[m, m/s, N, ...] Float noise between machines, measured: the landed bd955f2 and later commits
on an AMD EPYC (FMA, AVX2, no AVX-512) differ from the pins by up to 2.8e-8 m in position and
3.1e-8 m/s in velocity (the 1e-9 used until then held only on the machine that pinned them);
a one-ulp change of one setpoint moves the position by 1e-10 to 7e-10 m on one machine.
1e-6 m is issue 17's own "unchanged" criterion for flight results. Exact equality of the fast
paths with the reference code, on one machine, is what the other tests here assert."""


def mixed_setpoint_flight(cruise_steps: int = 400, hold_steps: int = 400,
                          compiled: bool | None = None) -> SimCore:
    """custom_hexa at 400 Hz in turbulence with estimate noise (seed 7): takeoff to 1.5 m
    (1600 steps), velocity (2, -1, -0.5) m/s NED with 0.4 rad/s yaw (cruise_steps), a rate
    burst that saturates the mixer (12), thrust + moment (8), a position hold (hold_steps).
    The defaults are the pinned flight (6.05 s)."""
    world = World(wind=(DrydenTurbulence((1.0, 1.0, 0.5), (20.0, 20.0, 10.0)),),
                  estimation=EstimationModel(pos_noise_m=0.02, vel_noise_m_s=0.01))
    core = SimCore("custom_hexa", world=world, seed=7, compiled=compiled)
    core.arm()
    core.set_task(Takeoff(alt_m=1.5))
    core.step(1600)
    core.set_task(None)
    core.set_setpoint(VelocitySetpoint((2.0, -1.0, -0.5), yaw_rate_rad_s=0.4))
    core.step(cruise_steps)
    core.set_setpoint(RateSetpoint((-6.0, 5.0, -4.0), 0.25))  # saturates the mixer
    core.step(12)
    core.set_setpoint(ThrustMomentSetpoint(30.0, (-2.0, 1.5, 1.0)))
    core.step(8)
    core.set_setpoint(PositionSetpoint((1.0, 0.5, -2.0)))
    core.step(hold_steps)
    return core


def test_short_closed_loop_flight_matches_the_numbers_before_the_speed_up():
    core = mixed_setpoint_flight()
    truth = core.truth
    got = {
        "t_s": core.t_s,
        "pos_ned_m": truth.pos_ned_m.tolist(),
        "vel_ned_m_s": truth.vel_ned_m_s.tolist(),
        "q_wxyz": truth.q_wxyz.tolist(),
        "omega_frd_rad_s": truth.omega_frd_rad_s.tolist(),
        "rotor_thrusts_n": core.rotor_thrusts_n.tolist(),
        "estimate_pos_ned_m": core.estimate.pos_ned_m.tolist(),
        "rate_int": list(core.cascade.rate_int),
        "vel_int": list(core.cascade.vel_int),
        "hover_thrust_estimate": core.cascade.hover_thrust_estimate,
    }
    for key, want in PINNED.items():
        assert got[key] == pytest.approx(want, abs=PINNED_TOL, rel=0.0), key


def assert_same_motor_steps(spec, fast, fast_step, ref, ref_step) -> None:
    """Feeds two JSBSimHexa models the same 1600 commands (negative, zero, above-limit and
    ordinary ones, spin-up and spin-down: every branch of the motor model, airborne and on
    the ground) through the given step functions; their states must stay the same bits."""
    rng = random.Random(11)
    m = spec.max_thrust_n
    clipped = airborne = 0
    for i in range(1600):
        level = 0.9 if (i // 200) % 2 == 0 else 0.15  # climb, then spin down and fall
        cmd = [rng.uniform(-0.1, 1.3) * m * level for _ in range(6)]
        if i % 7 == 0:
            cmd[i % 6] = 0.0
        fast_step(cmd)
        ref_step(cmd)
        assert fast.rotor_speed_rad_s == ref.rotor_speed_rad_s
        assert fast.rotor_thrust_n == ref.rotor_thrust_n
        assert fast.position_ned_m() == ref.position_ned_m()
        assert fast.velocity_ned_m_s() == ref.velocity_ned_m_s()
        assert fast.rates_frd() == ref.rates_frd() and fast.euler_rad() == ref.euler_rad()
        assert fast.t_s == ref.t_s
        clipped += max(cmd) > m  # a speed command above the rotor limit, clipped
        airborne += not fast.on_ground()
    assert clipped > 100 and 200 < airborne < 1500  # the limit and both ground states


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_unrolled_motor_model_step_is_the_reference_loop_bit_for_bit(vehicle):
    """`JSBSimHexa.step` (six rotors: `_step6`) against `step_reference`."""
    from sim_bridge.jsbsim_model import JSBSimHexa

    spec = load_vehicle_spec(vehicle)
    fast, ref = JSBSimHexa(spec, compiled=False), JSBSimHexa(spec, compiled=False)
    assert_same_motor_steps(spec, fast, fast.step, ref, ref.step_reference)


def test_checked_position_update_is_the_plain_update_bit_for_bit():
    """`PositionControl.update_checked` (the cascade's per-tick path) against
    `set_input_setpoint(TrajectorySetpoint.of(...))` + `update` on random valid inputs:
    velocity only, position only, both; small and large errors (the velocity limit, the
    tilt limit and the thrust limits hit), random integrator states and hover thrusts."""
    from sim_bridge.control.position_control import TrajectorySetpoint

    fast, ref = _cascade("custom_hexa").pc, _cascade("custom_hexa").pc
    rng = random.Random(23)
    limited = 0
    for i in range(3000):
        big = 8.0 if i % 5 == 0 else 0.5
        pos = tuple(rng.uniform(-3.0, 3.0) for _ in range(3))
        vel = tuple(rng.uniform(-2.0, 2.0) for _ in range(3))
        acc = [rng.uniform(-3.0, 3.0) for _ in range(3)]
        kind = i % 3
        pos_sp = [p + rng.uniform(-big, big) for p in pos] if kind != 0 else None
        vel_sp = [rng.uniform(-big, big) for _ in range(3)] if kind != 1 else None
        yaw = rng.uniform(-math.pi, math.pi)
        hover = rng.uniform(0.2, 0.6)
        if i % 50 == 0:
            integ = [rng.uniform(-2.0, 2.0) for _ in range(3)]
            fast.vel_int, ref.vel_int = list(integ), list(integ)
        for pc in (fast, ref):
            pc.hover_thrust = hover
            st = pc.states
            st.position, st.velocity, st.acceleration, st.yaw = pos, vel, list(acc), yaw
        ref.set_input_setpoint(TrajectorySetpoint.of(pos_sp, vel_sp, None, yaw))
        ok_ref = ref.update(0.01)
        ok_fast = fast.update_checked(0.01, pos_sp, vel_sp, yaw)
        assert ok_fast == ok_ref
        assert (fast.pos_sp, fast.vel_sp, fast.acc_sp, fast.thr_sp, fast.vel_int) == (
            ref.pos_sp, ref.vel_sp, ref.acc_sp, ref.thr_sp, ref.vel_int), i
        assert (fast.yaw_sp, fast.yawspeed_sp) == (ref.yaw_sp, ref.yawspeed_sp)
        limited += math.hypot(ref.vel_sp[0], ref.vel_sp[1]) > 0.999 * ref.vel_max_xy
    assert 100 < limited < 2900  # the horizontal velocity limit exercised, and not only it
