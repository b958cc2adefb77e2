"""The compiled outer loop (sim_bridge/_hotloop_outer.c) gives the bits of its Python twins, or
declines and leaves the Python to run: `position_update` is `Cascade.update_position_python`,
`hover_thrust_fuse` is `HoverThrustEstimator.fuse_python` (PX4's hover-thrust filter in air).

Two cascades, one routed through the kernel, one pure Python, take the same long sequence of
calls: states drifting, setpoints of every kind PX4's position controller takes (position,
velocity, both; far and near, so that the horizontal velocity limit takes each branch of
constrain_xy; the tilt and thrust limits and both anti-windups acting), landed spells, dt
changes, hover-thrust changes, and inputs the kernel must hand back (NaN and None items, an
acceleration setpoint, no setpoint at all, an int state, a NaN velocity). After every call
every output and every piece of state is compared for equal bits. Inputs on which the Python
raises make the compiled path raise the same error. The hover-thrust filter likewise takes
a long flight's worth of steps: in air and landed, disarmed resets, accepted and rejected
measurements and the recovery after a hover-thrust change, speeds above its noise thresholds,
the estimate at its bounds. The tests skip where the module was not built.
"""

from __future__ import annotations

import math
import random
import struct

import pytest

from airframe.params import load_vehicle_params
from airframe.spec import load_vehicle_spec
from sim_bridge import hotloop
from sim_bridge.control.cascade import Cascade
from sim_bridge.control.cascade_gains import param_value
from sim_bridge.control.hover_thrust_estimator import HoverThrustEstimator
from sim_bridge.control.mixer import HexaMixer

needs_built = pytest.mark.skipif(not hotloop.built(),
                                 reason="sim_bridge._hotloop not built (make setup builds it)")
NAN = math.nan


def _bits(values) -> bytes:
    """The exact doubles (signed zeros and NaNs included) of floats."""
    return struct.pack(f"{len(values)}d", *values)


def _pair(vehicle: str = "custom_hexa") -> tuple[Cascade, Cascade, dict]:
    """(compiled, reference, counts): counts["declined"] counts the kernel's None answers."""
    spec = load_vehicle_spec(vehicle)
    params = load_vehicle_params(vehicle)
    fast, ref = (Cascade(HexaMixer.from_spec(spec), params, spec.hover_thrust_norm)
                 for _ in range(2))
    kernel = hotloop.kernels(True).position_update
    counts = {"calls": 0, "declined": 0}

    def counted(*args):
        counts["calls"] += 1
        out = kernel(*args)
        counts["declined"] += out is None
        return out

    fast.use_position_kernel(counted)
    return fast, ref, counts


def _state(c: Cascade) -> tuple:
    pc = c.pc
    return (_bits(pc.pos_sp), _bits(pc.vel_sp), _bits(pc.acc_sp), _bits(pc.thr_sp),
            _bits((pc.yaw_sp, pc.yawspeed_sp, pc.hover_thrust)), _bits(pc.vel_int),
            _bits(c.vel_dot), c._vel_prev is None or _bits(c._vel_prev), c.setpoint_valid)


def _setpoint(rng: random.Random, i: int, pos: list[float], kp_xy: float, vmax: float):
    """(pos_sp, vel_ff, acc_ff) of the kind i selects, around the position pos."""
    kind = i % 9
    near = [p + rng.gauss(0.0, 0.4) for p in pos]
    if kind == 0:  # hold a nearby point
        return near, None, None
    if kind == 1:  # a far point: the position correction alone exceeds the limit
        return [p + rng.gauss(0.0, 25.0) for p in pos], None, None
    if kind == 2:  # velocity only, sometimes beyond every limit
        big = 20.0 if rng.random() < 0.3 else 3.0
        return None, [rng.uniform(-big, big) for _ in range(3)], None
    if kind == 3:  # on the point, a large feed-forward: the correction is below 1 mm/s
        return ([p + rng.gauss(0.0, 1e-5) for p in pos],
                [rng.uniform(-15.0, 15.0), rng.uniform(-15.0, 15.0), rng.gauss(0.0, 1.0)], None)
    if kind == 4:  # feed-forward equal to the correction, the sum over the limit
        err = [rng.gauss(0.0, 1.0), rng.gauss(0.0, 1.0)]
        n = math.hypot(*err) or 1.0
        scale = 0.6 * vmax / (kp_xy * n)
        sp = [pos[0] + err[0] * scale, pos[1] + err[1] * scale, pos[2]]
        return sp, [kp_xy * (sp[0] - pos[0]), kp_xy * (sp[1] - pos[1]), 0.0], None
    if kind == 5:  # position and velocity, the usual guidance output
        return near, [rng.gauss(0.0, 2.0) for _ in range(3)], None
    if kind == 6:  # what the kernel hands back: not-set items, or an acceleration
        return rng.choice((
            ([None, None, pos[2]], [0.5, 0.0, None], None),
            ([NAN, NAN, pos[2]], [0.5, -0.2, NAN], None),
            (near, None, [rng.gauss(0.0, 3.0) for _ in range(3)]),
            (None, None, None),
            ([int(p) for p in pos], None, None),
        ))
    if kind == 7:  # a big climb or descent: vertical saturation and its anti-windup
        return [pos[0], pos[1], pos[2] + rng.choice((-40.0, 40.0))], None, None
    return near, [rng.uniform(-8.0, 8.0), rng.uniform(-8.0, 8.0), 0.0], None


@needs_built
@pytest.mark.parametrize("vehicle", ("custom_hexa", "typhoon_h480"))
def test_compiled_position_loop_is_the_python_loop_bit_for_bit(vehicle):
    fast, ref, counts = _pair(vehicle)
    assert fast.update_position == fast._update_position_compiled
    assert ref.update_position == ref.update_position_python
    rng = random.Random(11)
    kp_xy, vmax = ref.pc.pos_p[0], ref.pc.vel_max_xy
    pos, vel = [0.0, 0.0, -2.0], [0.0, 0.0, 0.0]
    tilted = limited_xy = saturated = landed_calls = 0
    for i in range(6000):
        vel = [0.95 * v + rng.gauss(0.0, 0.3) for v in vel]
        pos = [p + v * 0.01 for p, v in zip(pos, vel, strict=True)]
        pos_sp, vel_ff, acc_ff = _setpoint(rng, i, pos, kp_xy, vmax)
        dt = 0.01 if i % 300 else rng.choice((0.02, 0.0, 0.004))
        yaw = rng.uniform(-4.0, 4.0) if i % 97 else rng.choice((NAN, 0.0, -0.0, 7.0))
        landed = rng.random() < 0.05
        if i % 400 == 0:
            fast.hover_thrust_estimate = ref.hover_thrust_estimate = rng.uniform(0.2, 0.8)
        # (a lost velocity estimate now and then: the failsafe path)
        state = (tuple(pos), (NAN, vel[1], vel[2]) if i % 500 == 250 else tuple(vel))
        got = fast.update_position(dt, *state, pos_sp, vel_ff, acc_ff, yaw, landed)
        want = ref.update_position(dt, *state, pos_sp, vel_ff, acc_ff, yaw, landed)
        assert _bits((*got[0], got[1])) == _bits((*want[0], want[1])), i
        assert _state(fast) == _state(ref), i
        acc, thr = ref.pc.acc_sp, ref.pc.thr_sp
        tilted += math.atan2(math.hypot(acc[0], acc[1]), 9.80665) > ref.pc.tilt_max_rad
        saturated += math.sqrt(thr[0] ** 2 + thr[1] ** 2 + thr[2] ** 2) > ref.pc.thr_max - 1e-9
        limited_xy += math.hypot(*ref.pc.vel_sp[:2]) > vmax - 1e-9
        landed_calls += landed
        if i % 500 == 250:  # the NaN stays in the velocity derivative filter: start afresh
            fast.reset()
            ref.reset()
    # signed zeros where a limit acts on one axis only (0.0 + -0.0 is 0.0: the order shows)
    for vel_ff in ((0.0, 20.0, 0.0), (-0.0, -20.0, 0.0), (20.0, 0.0, -0.0), (0.0, 0.0, 30.0)):
        for c in (fast, ref):
            c.reset()
        args = (0.01, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), None, vel_ff, None, 0.0, False)
        got, want = fast.update_position(*args), ref.update_position(*args)
        assert _bits((*got[0], got[1])) == _bits((*want[0], want[1])), vel_ff
        assert _state(fast) == _state(ref), vel_ff
    # the limits acted in some calls, not all; the kernel took most calls, declined some
    assert 200 < tilted < 4000 and 200 < saturated < 4000 and 1000 < limited_xy < 5000
    assert landed_calls > 200
    assert counts["calls"] > 5000 and 300 < counts["declined"] < 1500


@needs_built
def test_compiled_position_loop_raises_where_the_python_raises():
    for change, error in ((lambda c: setattr(c, "hover_thrust_estimate", 0.0), ZeroDivisionError),
                          (lambda c: setattr(c.pc, "tilt_max_rad", -math.inf), ValueError),
                          (lambda c: setattr(c.pc, "vel_max_xy", -1.0), ZeroDivisionError)):
        fast, ref, counts = _pair()
        for c in (fast, ref):
            change(c)
        args = (0.01, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (0.0, 0.0, -2.0), None, None, 0.3,
                False)
        with pytest.raises(error):
            ref.update_position(*args)
        with pytest.raises(error):
            fast.update_position(*args)
        assert counts["declined"] == 1
    fast, ref, _ = _pair()
    args = (0.01, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (1.0, 0.0, -2.0), None, None, math.inf,
            False)
    with pytest.raises(ValueError):
        ref.update_position(*args)
    with pytest.raises(ValueError):
        fast.update_position(*args)


@needs_built
def test_position_kernel_checks_its_arguments():
    k = hotloop.kernels(True).position_update
    good = [0.01, 1.0, None, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), [0.0] * 3, (0.0, 0.0, -2.0),
            None, 0.0, 0.5, (1.0,) * 3, (1.0,) * 3, (0.1,) * 3, (0.0,) * 3, 5.0, 3.0, 1.0,
            0.8, 0.1, 1.0, 0.3, [0.0] * 3]
    assert len(k(*good)) == 6
    with pytest.raises(TypeError, match="22 arguments"):
        k(*good[:21])
    for index in (5, 21):  # the lists updated in place
        args = list(good)
        args[index] = (0.0,) * 3
        with pytest.raises(TypeError):
            k(*args)
    for index, other in ((3, (0.0, 0.0)), (10, "abc"), (0, 1), (6, (0.0, "x", 0.0))):
        args = list(good)
        args[index] = other
        assert k(*args) is None  # not the common case: the caller runs the Python


def _hte_pair(declined: list[int]) -> tuple[HoverThrustEstimator, HoverThrustEstimator]:
    params = load_vehicle_params("custom_hexa")
    fast, ref = (HoverThrustEstimator(lambda name: param_value(params, name)) for _ in range(2))
    kernel = hotloop.kernels(True).hover_thrust_fuse

    def counted(*args):
        out = kernel(*args)
        declined[0] += out is None
        return out

    fast.use_kernel(counted)
    return fast, ref


def _hte_state(h: HoverThrustEstimator) -> tuple:
    e = h.ekf
    return (_bits((e.hover_thrust, e.state_var, e.acc_var, e.acc_var_scale, e.dt_s, e.innov,
                   e.innov_var, e.innov_test_ratio, e._residual_lpf, e._signed_ratio_lpf,
                   h._t_s, h._requested_since_s)), h.valid, h.in_air, h._requested_valid)


@needs_built
def test_compiled_hover_thrust_filter_is_the_python_filter_bit_for_bit():
    declined = [0]
    fast, ref = _hte_pair(declined)
    rng = random.Random(13)
    true_hover = 0.2  # custom_hexa's MPC_THR_HOVER is 0.207: the estimate within [0.007, 0.407]
    accepted = rejected = bumped = at_bound = valid_calls = 0
    for i in range(8000):
        if i % 1500 == 700:  # a payload change: rejections, then the recovery (or the bound)
            true_hover = rng.choice((0.12, 0.3, 0.5))
        armed = i % 2000 < 1950  # disarmed spells reset the filter
        landed = i % 1000 < 30
        height = 0.5 if landed else rng.uniform(0.8, 5.0)
        fast_flight = i % 700 > 600  # speeds above HTE_VZ_THR and HTE_VXY_THR
        vel = ((rng.gauss(0.0, 8.0), rng.gauss(0.0, 8.0), rng.gauss(0.0, 3.0)) if fast_flight
               else (rng.gauss(0.0, 1.0), rng.gauss(0.0, 1.0), rng.gauss(0.0, 0.3)))
        thrust = true_hover * rng.uniform(0.8, 1.2) if i % 50 else rng.choice((0.0, 1.0))
        acc_up = 9.80665 * thrust / true_hover - 9.80665 + rng.gauss(0.0, 0.5)
        if 300 <= i % 700 < 330:
            acc_up += 30.0 if i % 1400 < 700 else -30.0  # a burst of outliers
        dt = 0.01 if i % 400 else rng.choice((0.0005, 0.02, 1.5))
        if i % 1000 == 500:  # what the kernel hands back: not floats
            vel, thrust = (0, 0, 0), 1
        args = (dt, armed, landed, height, vel, -acc_up, thrust)
        assert fast.update(*args) == ref.update(*args), i
        assert _hte_state(fast) == _hte_state(ref), i
        e = ref.ekf
        accepted += e.innov_test_ratio < 1.0
        rejected += e.innov_test_ratio >= 1.0
        bumped += e.innov_test_ratio >= 1.0 and abs(e._signed_ratio_lpf) > 0.2
        at_bound += e.hover_thrust in (e.hover_thrust_min, e.hover_thrust_max)
        valid_calls += ref.valid
    assert accepted > 4000 and 100 < rejected < 3000 and bumped > 20
    assert 100 < at_bound < 7000 and 1000 < valid_calls < 7000
    assert 5 < declined[0] < 50


@needs_built
def test_compiled_hover_thrust_filter_raises_where_the_python_raises():
    declined = [0]
    fast, ref = _hte_pair(declined)
    args = (0.01, True, False, 3.0, (0.0, 0.0, 0.0), 0.0, 0.5)
    for h in (fast, ref):
        h.ekf.gate_size = 0.0
    with pytest.raises(ZeroDivisionError):
        ref.update(*args)
    with pytest.raises(ZeroDivisionError):
        fast.update(*args)
    assert declined[0] == 1
