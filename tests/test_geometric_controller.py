"""Geometric velocity controller (thesis eq. 3.5): attitude construction, hover equilibrium,
tilt direction, integrators against steady disturbances, anti-windup, Omega_d estimate and the
PX4 rate-setpoint equivalence. Closed loops use a tiny rigid-body integrator written here
(eq. 3.1-3.2, no motors, no simulator)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from airframe.spec import GRAVITY_M_S2
from contract.so3 import exp_so3, hat, is_rotation, log_so3, rot_x, rot_y, rot_z, yaw_of
from gcs.offboard.controllers.gains import GeometricGains, preset_gains
from gcs.offboard.controllers.geometric import E3, GeometricVelocityController, desired_attitude
from gcs.offboard.controllers.thrust_model import ThrustModel


@dataclass(frozen=True)
class Inertial:
    mass_kg: float
    inertia_kg_m2: np.ndarray


TYPHOON = Inertial(2.25, np.diag([0.011, 0.015, 0.021]))
HEXA = Inertial(1.39, np.diag([0.0093, 0.0093, 0.0168]))
VEHICLES = {"typhoon_h480": TYPHOON, "custom_hexa": HEXA}


def controller(preset: str = "typhoon_h480", **overrides: float) -> GeometricVelocityController:
    body = VEHICLES[preset]
    gains = replace(preset_gains(preset), **overrides)
    model = ThrustModel.from_hover(body.mass_kg, thr_hover=0.45)
    return GeometricVelocityController(body, gains, model)


class RigidBody:
    """m dv/dt = m g e3 - f R e3 + F_ext; J dOmega/dt = M + M_ext - Omega x J Omega;
    dR/dt = R hat(Omega): semi-implicit Euler with an exact rotation update."""

    def __init__(self, body: Inertial, R: np.ndarray | None = None) -> None:
        self.m = body.mass_kg
        self.j = body.inertia_kg_m2
        self.j_inv = np.linalg.inv(self.j)
        self.v = np.zeros(3)
        self.p = np.zeros(3)
        self.R = np.eye(3) if R is None else R.copy()
        self.omega = np.zeros(3)

    def step(self, dt, f, m_body, f_ext, m_ext) -> None:
        acc = GRAVITY_M_S2 * E3 - (f / self.m) * (self.R @ E3) + f_ext / self.m
        self.v = self.v + acc * dt
        self.p = self.p + self.v * dt
        domega = self.j_inv @ (m_body + m_ext - np.cross(self.omega, self.j @ self.omega))
        self.omega = self.omega + domega * dt
        self.R = self.R @ exp_so3(self.omega * dt)


ZERO3 = np.zeros(3)


def fly(ctrl, body, seconds, v_des, dt=0.005, f_ext=ZERO3, m_ext=ZERO3, yaw=0.0, acc_ff=None,
        R0=None):  # fmt: skip
    """Closed loop at 200 Hz; v_des and acc_ff may be callables of time.
    Returns (body, outputs, times)."""
    rb = RigidBody(body, R0)
    outs, times = [], []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        vd = v_des(t) if callable(v_des) else v_des
        ff = acc_ff(t) if callable(acc_ff) else acc_ff
        out = ctrl.update(dt, rb.v, rb.R, rb.omega, vd, ff, yaw)
        rb.step(dt, out.thrust_n, out.moment_frd_nm, f_ext, m_ext)
        outs.append(out)
        times.append(t)
    return rb, outs, np.array(times)


# --- desired attitude ---------------------------------------------------------------------

direction = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).filter(
    lambda v: np.linalg.norm(v) > 1e-6
)


@settings(max_examples=500)
@given(direction, st.floats(1e-3, 1e4), st.floats(-2 * math.pi, 2 * math.pi))
@example((0.0, 1.9e-9, 1.0), 1.0, 0.0)  # 2 nrad from straight down: found by hypothesis
def test_R_d_is_a_rotation_along_any_force_not_pointing_down(d, magnitude, yaw) -> None:
    force = magnitude * np.array(d) / np.linalg.norm(d)
    r_d = desired_attitude(force, yaw)
    assert is_rotation(r_d), r_d
    # Thrust acts along -b3: -R_d e3 must point along the desired force.
    assert np.allclose(-r_d @ E3, force / magnitude, atol=1e-9)


@settings(max_examples=200)
@given(st.floats(-1e-7, 1e-7), st.floats(-1e-7, 1e-7), st.floats(-math.pi, math.pi))
def test_R_d_stays_a_rotation_next_to_straight_down(ex, ey, yaw) -> None:
    force = np.array([ex, ey, 1.0])
    r_d = desired_attitude(force, yaw)
    assert is_rotation(r_d)
    assert np.allclose(-r_d @ E3, force / np.linalg.norm(force), atol=1e-6)


def test_R_d_straight_down_is_the_heading_frame_upside_down() -> None:
    r_d = desired_attitude(np.array([0.0, 0.0, 5.0]), 0.7)
    assert is_rotation(r_d)
    assert np.allclose(r_d @ E3, -E3)
    assert yaw_of(r_d) == pytest.approx(0.7)


@pytest.mark.parametrize("yaw", [-3.0, -1.0, 0.0, 0.5, 2.0, math.pi])
def test_R_d_level_force_gives_exact_heading(yaw: float) -> None:
    r_d = desired_attitude(np.array([0.0, 0.0, -20.0]), yaw)
    assert np.allclose(r_d, rot_z(yaw), atol=1e-12)


# --- equilibrium and tilt -------------------------------------------------------------------


@pytest.mark.parametrize("preset", sorted(VEHICLES))
@pytest.mark.parametrize("yaw", [0.0, 1.2, -2.5])
def test_zero_errors_give_hover_thrust_and_zero_moment(preset: str, yaw: float) -> None:
    ctrl = controller(preset)
    body = VEHICLES[preset]
    v = np.array([0.3, -0.2, 0.1])
    for _ in range(20):
        out = ctrl.update(0.01, v, rot_z(yaw), np.zeros(3), v, None, yaw)
        assert out.thrust_n == pytest.approx(body.mass_kg * GRAVITY_M_S2, rel=1e-12)
        assert np.allclose(out.moment_frd_nm, 0.0, atol=1e-12)
        assert np.allclose(out.rates_sp_frd_rad_s, 0.0, atol=1e-12)
        assert out.thrust_norm == pytest.approx(0.45)
        assert np.allclose(out.e_R, 0.0) and np.allclose(out.e_v, 0.0)


@pytest.mark.parametrize(
    ("v_des", "axis_sign"),
    [
        ((1.0, 0.0, 0.0), (1, -1)),  # north: pitch nose down (negative body-y moment)
        ((-1.0, 0.0, 0.0), (1, +1)),  # south: nose up
        ((0.0, 1.0, 0.0), (0, +1)),  # east: roll right (positive body-x moment)
        ((0.0, -1.0, 0.0), (0, -1)),  # west: roll left
    ],
)
def test_constant_velocity_error_tilts_thrust_towards_the_desired_velocity(v_des, axis_sign):
    ctrl = controller()
    vd = np.array(v_des)
    out = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), vd, None, 0.0)
    thrust_dir = -out.R_d @ E3
    horizontal = thrust_dir[:2] / np.linalg.norm(thrust_dir[:2])
    assert horizontal @ vd[:2] == pytest.approx(1.0, abs=1e-12)
    # tan(tilt) = (k_v |e_v| + k_I |e_v| dt) / (m g)
    tilt = math.acos(-thrust_dir[2])
    assert math.tan(tilt) == pytest.approx((8.5 + 4.0 * 0.01) / (2.25 * GRAVITY_M_S2), rel=1e-9)
    axis, sign = axis_sign
    assert np.sign(out.moment_frd_nm[axis]) == sign
    assert np.sign(out.rates_sp_frd_rad_s[axis]) == sign
    assert out.moment_frd_nm[2] == pytest.approx(0.0, abs=1e-12)


def test_vertical_velocity_error_changes_thrust_only() -> None:
    ctrl = controller()
    up = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.array([0, 0, -0.5]), None, 0)
    ctrl.reset()
    down = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.array([0, 0, 0.5]), None, 0)
    hover = 2.25 * GRAVITY_M_S2
    assert up.thrust_n == pytest.approx(hover + 11.6 * 0.5 + 10.0 * 0.5 * 0.01)
    assert down.thrust_n == pytest.approx(hover - 11.6 * 0.5 - 10.0 * 0.5 * 0.01)
    assert np.allclose(up.moment_frd_nm, 0.0) and np.allclose(down.moment_frd_nm, 0.0)


def test_thrust_is_the_projection_on_the_current_body_axis() -> None:
    ctrl = controller()
    tilt = 0.4
    out = ctrl.update(0.01, np.zeros(3), rot_x(tilt), np.zeros(3), np.zeros(3), None, 0.0)
    assert out.thrust_n == pytest.approx(2.25 * GRAVITY_M_S2 * math.cos(tilt))
    assert out.moment_frd_nm[0] < 0.0  # rolled right, pushed back left
    upside_down = ctrl.update(0.01, np.zeros(3), rot_x(math.pi), np.zeros(3), np.zeros(3), None, 0)
    assert upside_down.thrust_n == 0.0


def test_feed_forward_acceleration_enters_the_force() -> None:
    ctrl = controller()
    out = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), [1.0, 0, 0], 0.0)
    assert np.allclose(out.force_des_ned_n, [2.25, 0.0, -2.25 * GRAVITY_M_S2])


def test_unset_yaw_holds_the_initial_heading() -> None:
    ctrl = controller()
    first = ctrl.update(0.01, np.zeros(3), rot_z(0.8), np.zeros(3), np.zeros(3), None, None)
    assert yaw_of(first.R_d) == pytest.approx(0.8)
    later = ctrl.update(0.01, np.zeros(3), rot_z(1.1), np.zeros(3), np.zeros(3), None, None)
    assert yaw_of(later.R_d) == pytest.approx(0.8)
    assert later.moment_frd_nm[2] < 0.0  # turned too far clockwise: turn back
    ctrl.reset()
    again = ctrl.update(0.01, np.zeros(3), rot_z(1.1), np.zeros(3), np.zeros(3), None, None)
    assert yaw_of(again.R_d) == pytest.approx(1.1)


# --- Omega_d and the PX4 equivalent --------------------------------------------------------


def test_omega_d_follows_a_constant_yaw_rate() -> None:
    ctrl = controller()
    rate = 0.5
    dt = 0.005
    for k in range(400):
        yaw = rate * k * dt
        out = ctrl.update(dt, np.zeros(3), rot_z(yaw), [0, 0, rate], np.zeros(3), None, yaw)
    assert np.allclose(out.omega_d_rad_s, [0.0, 0.0, rate], atol=1e-9)
    assert np.allclose(out.omega_d_dot_rad_s2, 0.0, atol=1e-6)
    # On the desired motion every error is zero and M is the gyroscopic term alone.
    assert np.allclose(out.e_Omega, 0.0, atol=1e-9) and np.allclose(out.e_R, 0.0, atol=1e-12)
    assert np.allclose(out.rates_sp_frd_rad_s, [0.0, 0.0, rate], atol=1e-9)
    assert np.allclose(out.moment_frd_nm, 0.0, atol=1e-9)


def test_omega_d_derivative_of_a_yaw_acceleration() -> None:
    ctrl = controller()
    acc, dt = 2.0, 0.002
    for k in range(750):  # up to 3 rad/s, below the 3.84 rad/s cap
        t = k * dt
        out = ctrl.update(dt, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), None,
                          0.5 * acc * t * t)  # fmt: skip
    # First-order filters lag a ramp by tau each: Omega_d ~ acc (t - tau).
    tau = 1.0 / (2 * math.pi * 15.0)
    assert out.omega_d_dot_rad_s2[2] == pytest.approx(acc, rel=0.02)
    assert out.omega_d_rad_s[2] == pytest.approx(acc * (t - tau), rel=0.02)


def test_a_step_command_does_not_become_a_feed_forward_impulse() -> None:
    ctrl = controller()
    hover = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), None, 0.0)
    step = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.array([2.0, 0, 0]), None, 0)
    # R_d jumps by 37 deg in one 10 ms step: 65 rad/s raw, capped.
    assert np.linalg.norm(log_so3(hover.R_d.T @ step.R_d)) > 0.6
    assert np.linalg.norm(step.omega_d_rad_s) == pytest.approx(3.84)
    assert np.linalg.norm(step.omega_d_dot_rad_s2) == pytest.approx(40.0)
    # Feedback k_R e_R + k_Omega e_Omega plus at most J * 40 rad/s^2 of feed-forward.
    assert abs(step.moment_frd_nm[1]) < 5.0 * 0.65 + 0.5 * 3.84 + 0.015 * 40.0


def test_gap_in_time_restarts_the_omega_d_estimate() -> None:
    ctrl = controller()
    ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), None, 0.0)
    fast = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), None, 0.2)
    assert fast.omega_d_rad_s[2] > 1.0
    gap = ctrl.update(0.5, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), None, 0.4)
    assert np.allclose(gap.omega_d_rad_s, 0.0) and np.allclose(gap.omega_d_dot_rad_s2, 0.0)


@settings(max_examples=100, deadline=None)
@given(
    st.tuples(*[st.floats(-0.6, 0.6)] * 3),
    st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    st.sampled_from(sorted(VEHICLES)),
)
def test_rate_setpoint_reproduces_the_feedback_moment(att, omega, v_des, preset) -> None:
    """M = -K_Omega (Omega - Omega_sp) + feed-forward terms: the PX4 path's rate loop with gain
    K_Omega gives the same feedback moment as eq. 3.5."""
    ctrl = controller(preset)
    g = ctrl.gains
    r = rot_z(att[2]) @ rot_y(att[1]) @ rot_x(att[0])
    w = np.array(omega)
    for _ in range(3):  # non-zero Omega_d, its rate and integrators
        out = ctrl.update(0.01, np.zeros(3), r, w, np.array(v_des), None, 0.3)
        v_des = tuple(0.9 * np.array(v_des))
    k_omega = np.array([g.k_Omega, g.k_Omega, g.k_Omegaz])
    j = ctrl.inertia_kg_m2
    rt_rd = r.T @ out.R_d
    feed_forward = np.cross(w, j @ w) - j @ (
        hat(w) @ rt_rd @ out.omega_d_rad_s - rt_rd @ out.omega_d_dot_rad_s2
    )
    rate_loop = -k_omega * (w - out.rates_sp_frd_rad_s)
    assert np.allclose(out.moment_frd_nm, rate_loop + feed_forward, atol=1e-9)


# --- closed loop: integrators, anti-windup ---------------------------------------------------


def test_velocity_integrator_removes_a_steady_wind_offset() -> None:
    wind_n = np.array([1.5, -1.0, 0.8])
    v_des = np.array([0.5, 0.0, 0.0])
    _, outs, t = fly(controller(), TYPHOON, 25.0, v_des, f_ext=wind_n)
    e_v = np.array([o.e_v for o in outs])
    final = np.abs(e_v[t > 23.0]).max(axis=0)
    assert np.all(final < 0.005), final
    # The integrator has learnt the wind force: k_I e_I = F_wind at equilibrium.
    e_i = outs[-1].e_I
    assert np.allclose([4.0 * e_i[0], 4.0 * e_i[1], 10.0 * e_i[2]], wind_n, rtol=0.02)

    # Without the integral terms the same wind leaves e_v = F / k_v.
    _, outs_p, t = fly(controller(k_I=0.0, k_Iz=0.0), TYPHOON, 25.0, v_des, f_ext=wind_n)
    offset = np.mean([o.e_v for o in outs_p[-200:]], axis=0)
    assert np.allclose(offset, wind_n / np.array([8.5, 8.5, 11.6]), rtol=0.02)
    assert np.all(np.abs(offset) > 0.06)


def test_rotation_integrator_removes_a_steady_moment_offset() -> None:
    # Table 4.1b has k_RI = 0.5 on roll/pitch: a constant off-centre moment (e.g. a CoG offset).
    m_ext = np.array([0.03, -0.02, 0.0])
    _, outs, t = fly(controller("custom_hexa"), HEXA, 20.0, np.zeros(3), m_ext=m_ext)
    assert np.all(np.abs(outs[-1].e_R[:2]) < 1e-3)
    assert np.allclose(0.5 * outs[-1].e_RI[:2], m_ext[:2], rtol=0.02)
    _, outs_p, _ = fly(controller("custom_hexa", k_RI=0.0), HEXA, 20.0, np.zeros(3), m_ext=m_ext)
    # Without it the attitude settles off by M / k_R (small-angle).
    assert np.allclose(outs_p[-1].e_R[:2], m_ext[:2] / 1.5, rtol=0.05)


def test_anti_windup_caps_the_integrators_and_unwinds_at_once() -> None:
    ctrl = controller(i_v_max_m=0.4, i_vz_max_m=0.2, i_R_max_rad_s=0.1, i_Rz_max_rad_s=0.05)
    vd = np.array([5.0, -5.0, 5.0])
    r = rot_x(0.3) @ rot_z(0.5)
    for _ in range(2_000):  # 20 s of a large constant error
        out = ctrl.update(0.01, np.zeros(3), r, np.zeros(3), vd, None, 0.0)
    e_i, e_ri = ctrl.integrators
    assert np.allclose(e_i, [-0.4, 0.4, -0.2])
    assert np.allclose(np.abs(e_ri), [0.1, 0.1, 0.05])
    # The integral force is bounded by k_I * limit.
    integral_force = out.force_des_ned_n - (-8.5 * out.e_v * [1, 1, 11.6 / 8.5])
    integral_force[2] += 2.25 * GRAVITY_M_S2
    assert np.allclose(np.abs(integral_force), [4.0 * 0.4, 4.0 * 0.4, 10.0 * 0.2])
    # When the error reverses the integrator leaves its limit on the next step.
    out = ctrl.update(0.01, np.zeros(3), r, np.zeros(3), -vd, None, 0.0)
    assert np.allclose(out.e_I, [-0.35, 0.35, -0.15])
    ctrl.reset()
    assert all(np.all(x == 0.0) for x in ctrl.integrators)


def test_feed_forward_reduces_tracking_error_on_a_turning_velocity() -> None:
    """A desired velocity rotating like on a circle (1 m/s, r = 2 m): feeding its rate forward
    removes most of the lag."""
    speed, omega = 1.0, 0.5

    def v_des(t):
        return speed * np.array([math.cos(omega * t), math.sin(omega * t), 0.0])

    def a_des(t):
        return speed * omega * np.array([-math.sin(omega * t), math.cos(omega * t), 0.0])

    def rms(outs, t):
        e = np.array([np.linalg.norm(o.e_v) for o in outs])[t > 8.0]
        return float(np.sqrt(np.mean(e**2)))

    _, with_ff, t = fly(controller(k_I=0.0), TYPHOON, 14.0, v_des, acc_ff=a_des)
    _, without, _ = fly(controller(k_I=0.0), TYPHOON, 14.0, v_des)
    # Without ff the lag is about m |a| / k_v = 2.25 * 0.5 / 8.5 = 0.13 m/s.
    assert rms(without, t) == pytest.approx(2.25 * speed * omega / 8.5, rel=0.1)
    assert rms(with_ff, t) < 0.2 * rms(without, t)


# Table 4.1b's rotation integral (k_RI / k_R = 1/3 s) still unwinds the transient after 6 s.
@pytest.mark.parametrize(("preset", "e_r_max"), [("typhoon_h480", 1e-3), ("custom_hexa", 0.02)])
def test_recovers_from_a_large_initial_tilt(preset: str, e_r_max: float) -> None:
    rb, outs, _ = fly(controller(preset), VEHICLES[preset], 6.0, np.zeros(3),
                      R0=rot_x(1.2) @ rot_y(-0.6))  # fmt: skip
    assert np.linalg.norm(rb.v) < 0.05
    assert np.linalg.norm(outs[-1].e_R) < e_r_max


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(dt_s=0.0), "dt_s must be finite and > 0"),
        (dict(dt_s=float("nan")), "dt_s"),
        (dict(vel_ned_m_s=[0.0, float("nan"), 0.0]), "vel_ned_m_s must be 3 finite numbers"),
        (dict(vel_des_ned_m_s=[0.0, 0.0]), "vel_des_ned_m_s must be 3 finite numbers"),
        (dict(omega_frd_rad_s=[0.0, 0.0, float("inf")]), "omega_frd_rad_s"),
        (dict(acc_ff_ned_m_s2=[1.0]), "acc_ff_ned_m_s2"),
        (dict(R_body_to_ned=2.0 * np.eye(3)), "R_body_to_ned must be a 3x3 rotation"),
        (dict(R_body_to_ned=np.diag([1.0, 1.0, -1.0])), "R_body_to_ned"),
        (dict(yaw_des_rad=float("nan")), "yaw_des_rad"),
    ],
)
def test_bad_inputs_are_rejected_with_the_argument_named(kwargs, message) -> None:
    args = dict(dt_s=0.01, vel_ned_m_s=np.zeros(3), R_body_to_ned=np.eye(3),
                omega_frd_rad_s=np.zeros(3), vel_des_ned_m_s=np.zeros(3), acc_ff_ned_m_s2=None,
                yaw_des_rad=0.0)  # fmt: skip
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        controller().update(**args)


def test_bad_inertial_data_is_rejected() -> None:
    gains: GeometricGains = preset_gains("typhoon_h480")
    with pytest.raises(ValueError, match="mass_kg"):
        GeometricVelocityController(Inertial(0.0, np.eye(3)), gains)
    with pytest.raises(ValueError, match="positive definite"):
        GeometricVelocityController(Inertial(1.0, np.diag([1.0, -1.0, 1.0])), gains)
    with pytest.raises(ValueError, match="3x3"):
        GeometricVelocityController(Inertial(1.0, np.eye(2)), gains)
    # Diagonal given as 3 numbers is accepted; without a thrust model thrust_norm is None.
    ctrl = GeometricVelocityController(Inertial(1.0, np.array([0.01, 0.01, 0.02])), gains)
    out = ctrl.update(0.01, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
    assert out.thrust_norm is None
