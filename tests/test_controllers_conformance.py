"""Every registered controller plug-in honours the one interface (gcs.offboard.controllers).

Given the same inputs (snapshots, sequencer outputs, commanded velocities, yaw): a setpoint
of the kind the controller declares, every field finite, within the limits it declares
(speed, thrust, body rates), and ``reset`` + ``start`` make it stateless (the same inputs
after a reset give the same outputs, even after live controls).
"""

from __future__ import annotations

import math
from dataclasses import astuple

import numpy as np
import pytest

from airframe.spec import load_vehicle_spec
from contract.frames import quat_from_euler
from contract.setpoints import setpoint_kind
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import compile_path
from gcs.mission.io import load_mission
from gcs.mission.sequencer import Sequencer
from gcs.offboard.controllers import (
    CONTROLLERS,
    ControlKind,
    ControllerOptions,
    ControlRequest,
    OutputLimits,
    UnknownControllerError,
    make_controller,
)
from gcs.offboard.controllers.registry import OVER_MAVLINK

MISSION = load_mission("examples/thesis-circle.json")
PATH = compile_path(MISSION)
SPEC = load_vehicle_spec("custom_hexa")
YAW = 0.3
DT = 0.01


def snapshot(k: int) -> VehicleSnapshot:
    """A varied but plausible state at tick k: near the circle, moving, tilted, rotating."""
    a = 0.05 * k
    pos = (2.0 * math.cos(a) + 0.1 * math.sin(3 * a), 2.0 * math.sin(a), -1.5 + 0.05 * math.sin(a))
    vel = (-0.4 * math.sin(a), 0.4 * math.cos(a), 0.02 * math.cos(2 * a))
    q = quat_from_euler(0.08 * math.sin(a), -0.06 * math.cos(a), YAW + 0.1 * math.sin(a))
    omega = (0.2 * math.cos(a), -0.1 * math.sin(2 * a), 0.05)
    t = k * DT
    return VehicleSnapshot(t_s=t, pos_ned_m=pos, vel_ned_m_s=vel, pos_t_s=t, q_wxyz=q,
                           omega_frd_rad_s=omega, attitude_t_s=t, position_samples=k + 1,
                           yaw_rad=YAW, armed=True)  # fmt: skip


def inputs(n: int = 120) -> list[tuple[float, VehicleSnapshot, object, np.ndarray]]:
    """(t, snapshot, guidance, commanded velocity) per tick, from one sequencer run."""
    seq = Sequencer(PATH)
    out = []
    for k in range(n):
        snap = snapshot(k)
        g = seq.step(np.array(snap.pos_ned_m), snap.t_s)
        out.append((snap.t_s, snap, g, np.asarray(g.vel_ned_m_s, dtype=float)))
    return out


INPUTS = inputs()


def build(name: str):
    return make_controller(name, PATH, MISSION, ControllerOptions(spec=SPEC))


def fly(ctrl) -> list:
    t0, snap0, _, _ = INPUTS[0]
    ctrl.start(t0, snap0)
    return [ctrl.control(t, snap, g, v, YAW) for t, snap, g, v in INPUTS]


def _flat(x) -> list[float]:
    if x is None:
        return []
    if isinstance(x, int | float):
        return [float(x)]
    return [v for item in x for v in _flat(item)]


def within(sp, limits: OutputLimits) -> list[str]:
    """What in setpoint ``sp`` breaks ``limits`` (empty: nothing)."""
    bad = []
    tol = 1e-9
    vel = getattr(sp, "vel_ned_m_s", None)
    if limits.max_speed_m_s is not None and vel is not None:
        speed = float(np.linalg.norm(vel))
        if speed > limits.max_speed_m_s * (1 + tol):
            bad.append(f"speed {speed} > {limits.max_speed_m_s}")
    thrust_n = getattr(sp, "thrust_n", None)
    if limits.thrust_n is not None and thrust_n is not None:
        lo, hi = limits.thrust_n
        if not lo <= thrust_n <= hi:
            bad.append(f"thrust {thrust_n} N outside {limits.thrust_n}")
    thrust_norm = getattr(sp, "thrust_norm", None)
    if limits.thrust_norm is not None and thrust_norm is not None:
        lo, hi = limits.thrust_norm
        if not lo <= thrust_norm <= hi:
            bad.append(f"thrust {thrust_norm} outside {limits.thrust_norm}")
    rates = getattr(sp, "rates_frd_rad_s", None)
    if limits.max_rate_rad_s is not None and rates is not None:
        top = max(abs(r) for r in rates)
        if top > limits.max_rate_rad_s * (1 + tol):
            bad.append(f"body rate {top} > {limits.max_rate_rad_s}")
    return bad


@pytest.mark.parametrize("name", CONTROLLERS)
def test_setpoints_of_the_declared_kind_finite_and_within_the_declared_limits(name: str) -> None:
    ctrl = build(name)
    assert ctrl.name == name
    for sp in fly(ctrl):
        assert setpoint_kind(sp) == ctrl.kind
        values = _flat(astuple(sp))
        assert values and all(math.isfinite(v) for v in values), sp
        assert not within(sp, ctrl.output_limits()), (sp, within(sp, ctrl.output_limits()))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_reset_makes_it_stateless(name: str) -> None:
    fresh = fly(build(name))
    ctrl = build(name)
    fly(ctrl)
    ctrl.live(1.0, ControlRequest(ControlKind.SET_SPEED, 0.2, 0.5))
    ctrl.live(1.0, ControlRequest(ControlKind.PAUSE, ramp_s=0.0))
    ctrl.control(*INPUTS[-1][:4], YAW)
    ctrl.reset()
    assert fly(ctrl) == fresh
    ctrl.reset()
    assert fly(ctrl) == fresh


@pytest.mark.parametrize("name", CONTROLLERS)
def test_finished_and_hold_point_answer_the_loop(name: str) -> None:
    ctrl = build(name)
    fly(ctrl)
    _, _, g, _ = INPUTS[-1]
    assert ctrl.finished(INPUTS[-1][0], g) in (True, False)
    hold = ctrl.hold_point(INPUTS[-1][0], g)
    assert np.shape(hold) == (3,) and np.all(np.isfinite(hold))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_what_crosses_mavlink_is_declared(name: str) -> None:
    ctrl = build(name)
    assert ctrl.in_process_only == (name not in OVER_MAVLINK)
    assert ctrl.in_process_only == (ctrl.kind == "thrust_moment")


def test_unknown_names_and_missing_options_are_refused() -> None:
    with pytest.raises(UnknownControllerError, match="unknown controller 'pid'"):
        make_controller("pid", PATH, MISSION)
    with pytest.raises(UnknownControllerError, match="needs the vehicle spec"):
        make_controller("geometric", PATH, MISSION)
    with pytest.raises(UnknownControllerError, match="needs a path"):
        make_controller("trajectory", None, None)
