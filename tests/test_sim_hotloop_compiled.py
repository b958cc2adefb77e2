"""The compiled per-step kernels (sim_bridge/_hotloop.c) give the bits of their Python twins.

`rate_mix6` is `Cascade.update_rates_python` (rate PID + six-rotor mix), `motor6` is
`JSBSimHexa._step6` (rotor model + the JSBSim step), `unit_quat` is `unit_quat_from_euler` and
`attitude_p` is `Cascade.update_attitude_python` (PX4's attitude P law; the position loop
and hover-thrust filter have their own file, test_sim_hotloop_outer.py), written in C with the
same operations in the same order and no fused multiply-add. So every comparison here is
exact equality: on random inputs that take every branch (saturating mixes, frozen
integrators, landed, negative and above-limit rotor commands, spin-up and spin-down, airborne
and on the ground, the attitude law's degenerate and limited cases), and on a whole
closed-loop flight in turbulence with estimate noise, flown once each way. The Python
code stays the reference; the tests skip (with the reason) where the module was not built.
"""

from __future__ import annotations

import dataclasses
import math
import random
import struct

import pytest

from airframe.params import load_vehicle_params
from airframe.spec import load_vehicle_spec
from sim_bridge import hotloop
from sim_bridge.control.cascade import Cascade
from sim_bridge.control.mixer import HexaMixer
from sim_bridge.core import SimCore
from sim_bridge.jsbsim_model import JSBSimHexa, unit_quat_from_euler
from tests.test_sim_perf_equivalence import assert_same_motor_steps, mixed_setpoint_flight

VEHICLES = ("custom_hexa", "typhoon_h480")
needs_built = pytest.mark.skipif(not hotloop.built(),
                                 reason="sim_bridge._hotloop not built (make setup builds it)")


def _cascade(vehicle: str, compiled: bool) -> Cascade:
    spec = load_vehicle_spec(vehicle)
    c = Cascade(HexaMixer.from_spec(spec), load_vehicle_params(vehicle), spec.hover_thrust_norm)
    if compiled:
        assert c.use_rate_kernel(hotloop.kernels(True).rate_mix6)
    return c


@needs_built
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiled_rate_loop_and_mix_are_the_python_path_bit_for_bit(vehicle):
    fast, ref = _cascade(vehicle, True), _cascade(vehicle, False)
    assert fast.update_rates == fast._update_rates_compiled
    assert ref.update_rates == ref.update_rates_python
    rng = random.Random(3)
    dt = 1.0 / 400.0
    rates = (0.0, 0.0, 0.0)
    saturated = frozen = landed_steps = 0
    for i in range(3000):
        # body rates a mean-reverting random walk; every third block of 100 steps large
        # setpoints drive the mixer to saturation (and the integrators to their limits)
        rates = tuple(0.98 * r + rng.gauss(0.0, 0.002) for r in rates)
        big = 3.0 if (i // 100) % 3 == 2 else 0.1
        sp = tuple(rng.uniform(-big, big) for _ in range(3))
        thrust = rng.uniform(0.3, 0.7) if i % 50 else rng.choice((0.0, 1.0))
        landed = rng.random() < 0.05
        step_dt = dt if i % 400 else 2.0 * dt  # a changed dt re-derives the D filter's alpha
        frozen += any(ref._sat_pos) or any(ref._sat_neg)  # flags going into this step
        a = fast.update_rates(step_dt, rates, sp, thrust, landed)
        b = ref.update_rates(step_dt, rates, sp, thrust, landed)
        assert a == b, i
        assert fast.rate_int == ref.rate_int, i
        assert fast._sat_pos == ref._sat_pos and fast._sat_neg == ref._sat_neg, i
        assert fast._ang_acc == ref._ang_acc, i
        assert fast.allocated_thrust_norm == ref.allocated_thrust_norm, i
        saturated += any(ref._sat_pos) or any(ref._sat_neg)
        landed_steps += landed
    assert 300 < saturated < 2500 and frozen > 300 and landed_steps > 100  # every path taken


@needs_built
def test_compiled_rate_loop_takes_new_gains_from_set_params():
    fast, ref = _cascade("custom_hexa", True), _cascade("custom_hexa", False)
    for c in (fast, ref):
        c.update_rates(0.0025, (0.0, 0.0, 0.0), (0.5, -0.5, 0.2), 0.5, False)
    before = fast.update_rates(0.0025, (0.01, 0.0, 0.0), (0.5, -0.5, 0.2), 0.5, False)
    ref.update_rates(0.0025, (0.01, 0.0, 0.0), (0.5, -0.5, 0.2), 0.5, False)
    params = load_vehicle_params("custom_hexa")
    params.allow_unknown = True  # the FF gains are PX4's (default 0), not in param_meta
    params.set("MC_ROLLRATE_P", 0.3)
    params.set("MC_ROLLRATE_FF", 0.1, 9)  # MAV_PARAM_TYPE_REAL32
    params.set("MC_YAWRATE_FF", -0.05, 9)
    for c in (fast, ref):
        c.set_params(params)
    for _ in range(3):
        got = fast.update_rates(0.0025, (0.01, 0.0, 0.0), (0.5, -0.5, 0.2), 0.5, False)
        want = ref.update_rates(0.0025, (0.01, 0.0, 0.0), (0.5, -0.5, 0.2), 0.5, False)
        assert got == want and fast.rate_int == ref.rate_int
    assert got != before  # the new P and feed-forward act


@needs_built
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiled_motor_model_step_is_the_python_step_bit_for_bit(vehicle):
    spec = load_vehicle_spec(vehicle)
    fast, ref = JSBSimHexa(spec, compiled=True), JSBSimHexa(spec, compiled=False)
    assert fast.compiled and not ref.compiled
    assert_same_motor_steps(spec, fast, fast.step, ref, ref.step)


@needs_built
def test_a_closed_loop_flight_is_the_same_bits_compiled_or_not():
    fast, ref = [mixed_setpoint_flight(800, 2000, compiled=c) for c in (True, False)]
    assert fast._fdm.compiled and not ref._fdm.compiled
    assert fast.cascade.update_attitude == fast.cascade._update_attitude_compiled
    assert fast.cascade.update_position == fast.cascade._update_position_compiled
    assert fast.cascade.hte._fuse_kernel is not None and ref.cascade.hte._fuse_kernel is None
    for attr in ("pos_ned_m", "vel_ned_m_s", "q_wxyz", "omega_frd_rad_s"):
        assert getattr(fast.truth, attr).tolist() == getattr(ref.truth, attr).tolist(), attr
    assert fast.rotor_thrusts_n.tolist() == ref.rotor_thrusts_n.tolist()
    assert fast.estimate.pos_ned_m.tolist() == ref.estimate.pos_ned_m.tolist()
    assert fast.cascade.rate_int == ref.cascade.rate_int
    assert fast.cascade.hover_thrust_estimate == ref.cascade.hover_thrust_estimate
    assert fast.t_s == ref.t_s == pytest.approx(11.05)


def _bits(values) -> bytes:
    """The exact doubles (signed zeros and NaNs included) of a tuple of floats."""
    return struct.pack(f"{len(values)}d", *values)


def _random_quat(rng: random.Random) -> tuple[float, float, float, float]:
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(c * c for c in q))
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


@needs_built
def test_compiled_euler_to_quaternion_is_the_python_conversion_bit_for_bit():
    unit_quat = hotloop.kernels(True).unit_quat
    rng = random.Random(5)
    angles = [tuple(rng.uniform(-4.0, 4.0) for _ in range(3)) for _ in range(5000)]
    angles += [(0.0, 0.0, 0.0), (-0.0, 0.0, -0.0), (math.pi, -math.pi / 2, 2 * math.pi),
               (1e10, -1e-300, 3.0), (math.nan, 0.1, 0.2), (0.1, 0.2, 1e308)]
    for a in angles:
        assert _bits(unit_quat(*a)) == _bits(unit_quat_from_euler(*a)), a
    for a in ((math.inf, 0.0, 0.0), (0.0, -math.inf, 0.0)):  # math.cos refuses infinity
        with pytest.raises(ValueError):
            unit_quat_from_euler(*a)
        with pytest.raises(ValueError):
            unit_quat(*a)


@needs_built
def test_compiled_attitude_law_is_the_python_law_bit_for_bit():
    kernel = hotloop.kernels(True).attitude_p
    fast, ref = _cascade("custom_hexa", False), _cascade("custom_hexa", False)
    fast.use_attitude_kernel(kernel)
    assert fast.update_attitude == fast._update_attitude_compiled
    assert ref.update_attitude == ref.update_attitude_python
    rng = random.Random(9)
    cases = []
    for i in range(6000):
        q = _random_quat(rng)
        if i % 4 == 0:  # a small error: the usual case, mostly inside the rate limits
            dq = (1.0, *(rng.gauss(0.0, 0.05) for _ in range(3)))
            n = math.sqrt(sum(c * c for c in dq))
            q_sp = tuple(
                c / n for c in (q[0] * dq[0] - q[1] * dq[1] - q[2] * dq[2] - q[3] * dq[3],
                                q[0] * dq[1] + q[1] * dq[0] + q[2] * dq[3] - q[3] * dq[2],
                                q[0] * dq[2] - q[1] * dq[3] + q[2] * dq[0] + q[3] * dq[1],
                                q[0] * dq[3] + q[1] * dq[2] - q[2] * dq[1] + q[3] * dq[0]))
        else:
            q_sp = _random_quat(rng)
        ff = (0.0, rng.uniform(-2.0, 2.0))[i % 2]
        cases.append((q, q_sp, ff))
    # degenerate: the target's z axis opposite the body's (the reduced rotation undefined),
    # the target itself, identity, a NaN setpoint
    cases += [((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), 0.0),
              ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), 0.3),
              ((0.0, 0.6, 0.8, 0.0), (1.0, 0.0, 0.0, 0.0), 0.0),
              ((0.5, 0.5, 0.5, 0.5), (0.5, 0.5, 0.5, 0.5), 0.0),
              ((1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), -0.0),
              ((1.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 0.0), 0.0)]
    limited = 0
    for weight in (1.0, 0.4, 5e-5, 0.0):  # MC_YAW_WEIGHT, and below the gain division's 1e-4
        for c in (fast, ref):
            c.gains = dataclasses.replace(c.gains, yaw_weight=weight)
        for q, q_sp, ff in cases:
            got, want = fast.update_attitude(q, q_sp, ff), ref.update_attitude(q, q_sp, ff)
            assert _bits(got) == _bits(want), (weight, q, q_sp, ff)
            limited += any(abs(r) == m for r, m in zip(want, ref.gains.rate_max, strict=True))
    assert 1000 < limited < 20000  # the rate limits acted in some cases, not all


def test_the_environment_switch_turns_the_compiled_path_off(monkeypatch):
    monkeypatch.setenv(hotloop.PURE_PYTHON_ENV, "1")
    assert hotloop.kernels() is None
    core = SimCore("custom_hexa")
    assert not core._fdm.compiled
    assert core.cascade.update_rates == core.cascade.update_rates_python
    assert core.cascade.update_attitude == core.cascade.update_attitude_python
    assert core.cascade.update_position == core.cascade.update_position_python
    assert core.cascade.hte._fuse_kernel is None
    assert core._unit_quat is unit_quat_from_euler
    monkeypatch.setenv(hotloop.PURE_PYTHON_ENV, "0")
    assert (hotloop.kernels() is not None) == hotloop.built()
    assert hotloop.kernels(False) is None
    if not hotloop.built():
        with pytest.raises(ImportError, match="make setup"):
            hotloop.kernels(True)


@needs_built
def test_wrong_shapes_raise_instead_of_reading_memory():
    k = hotloop.kernels(True)
    c = _cascade("custom_hexa", False)
    good = [0.0025, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), 0.5, False, None, 0.0, [0.0] * 3,
            [0.0] * 3, [False] * 3, [False] * 3, (0.1,) * 15, 1.0,
            (c.mixer._uniform_c, *c.mixer._r6, *c.mixer._p6, *c.mixer._y6, 10.0), [0.0] * 3]
    assert len(k.rate_mix6(*good)) == 6
    for index, bad, err in ((1, (0.0, 0.0), ValueError), (7, (0.0, 0.0, 0.0), TypeError),
                            (11, (0.1,) * 14, ValueError), (13, "x" * 20, TypeError)):
        args = list(good)
        args[index] = bad
        with pytest.raises(err):
            k.rate_mix6(*args)
    with pytest.raises(TypeError, match="15 arguments"):
        k.rate_mix6(*good[:14])
    with pytest.raises(TypeError, match="7 arguments"):
        k.motor6([1.0] * 6)
    with pytest.raises(TypeError, match="3 arguments"):
        k.unit_quat(0.0, 0.0)
    with pytest.raises(TypeError):
        k.unit_quat(0.0, "x", 0.0)
    att = [(1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), 0.0, (6.5, 6.5, 2.8), 0.4, (3.8,) * 3]
    assert k.attitude_p(*att) == (0.0, 0.0, 0.0)
    for index, bad in ((0, (1.0, 0.0, 0.0)), (3, (1.0, 2.0)), (5, (1.0,) * 4)):
        args = list(att)
        args[index] = bad
        with pytest.raises(ValueError):
            k.attitude_p(*args)
    with pytest.raises(TypeError, match="6 arguments"):
        k.attitude_p(*att[:5])
