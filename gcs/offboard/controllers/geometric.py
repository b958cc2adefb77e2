"""Geometric velocity-tracking controller: Lee, Leok & McClamroch (2010) on SE(3), adapted as
in the thesis (eq. 3.5): no desired position, only a desired velocity (from the velocity
field), integral terms on the velocity and rotation errors, gains split into xy and z.

Frames: local NED (e3 = [0, 0, 1] points down), body FRD, R rotates body FRD into NED. The
thrust f [N] acts along -b3 (body up); the moment M [N m] is in body FRD.

Per step (dt_s):
  e_v   = v - v_d                                   (NED; xy gains on north/east, z on down)
  e_I  += e_v dt, clipped (anti-windup)             [m]
  A     = -K_v e_v - K_I e_I - m g e3 + m a_ff      desired thrust force vector [N, NED]
  f     = max(0, -A . R e3)
  b3d   = -A / |A|;   R_d = S(e3 -> b3d) Rz(yaw_d)   (S = shortest rotation; see below)
  Omega_d, dOmega_d/dt: finite difference of the log map of R_d, low-pass filtered
  e_R   = 1/2 vee(R_d^T R - R^T R_d),   e_Omega = Omega - R^T R_d Omega_d
  e_RI += e_R dt, clipped                           [rad s]
  M     = -K_R e_R - K_Omega e_Omega - K_RI e_RI + Omega x J Omega
          - J (hat(Omega) R^T R_d Omega_d - R^T R_d dOmega_d/dt)
with K_x = diag(k_x, k_x, k_xz): xy gains on body x/y (roll/pitch), z gains on body z (yaw)
for the rotational terms. a_ff is an optional feed-forward acceleration (the velocity field's
own rate of change along the motion, gcs.offboard.controllers.field_feedforward, and optionally the
acceleration that cancels the airframe drag at v_d); the thesis omits it (a_ff = 0).

Desired attitude: R_d tilts the level, yaw_d-headed frame by the shortest rotation that takes
e3 onto b3d. This is a rotation for every desired force except one pointing straight down
(b3d = -e3, i.e. the vehicle would have to fly inverted to produce it): then R_d is the
yaw_d-headed frame rolled by pi about its x axis (upside down). If |A| is (numerically) zero
the previous b3d is kept (level before the first step).

Omega_d: R_d(k) = R_d(k-1) exp(hat(Omega_d) dt)  =>  Omega_d_raw = log(R_d(k-1)^T R_d(k)) / dt,
then a first-order low-pass at gains.omega_d_cutoff_hz; its derivative is the finite
difference of the filtered Omega_d, low-passed with the same cutoff. Both norms are capped
(gains.omega_d_max_rad_s, gains.omega_d_dot_max_rad_s2) so that a step in the command does
not become an impulse of feed-forward moment. On the first step after
construction/reset or after a gap longer than max_gap_s both are zero.

PX4 (attitude-rate) equivalent: collective thrust normalised with the vehicle's thrust curve
and the body-rate setpoint
  Omega_sp = R^T R_d Omega_d - K_Omega^-1 (K_R e_R + K_RI e_RI),
chosen so that a rate loop producing M = -K_Omega (Omega - Omega_sp) reproduces the feedback
part of eq. 3.5; the attitude gain is K_Omega^-1 K_R (10 1/s roll/pitch, 3.3 1/s yaw for
Table 4.1a, 7.1 and 3.3 for 4.1b, close to PX4's MC_*_P), so the same gains serve both paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from airframe.spec import GRAVITY_M_S2, VehicleSpec
from contract.so3 import (
    cross3,
    det3,
    hat,
    log_so3,
    rot_to_quat,
    rot_x,
    rot_z,
    shortest_rotation,
    vee,
    yaw_of,
)
from gcs.offboard.controllers.gains import GeometricGains
from gcs.offboard.controllers.thrust_model import ThrustModel

E3 = np.array([0.0, 0.0, 1.0])
_EYE3 = np.eye(3)
_ROTATION_TOL = 1e-6
_MIN_FORCE_N = 1e-9


class InertialLike(Protocol):
    """Rigid-body data the controller needs (airframe.spec.VehicleSpec satisfies it)."""

    mass_kg: float
    inertia_kg_m2: np.ndarray


@dataclass(frozen=True)
class GeometricOutput:
    """One controller step.

    thrust_n: collective thrust f [N] along body -z (>= 0); moment_frd_nm: M [N m] body FRD;
    thrust_norm: f through the thrust curve, [0..1] (None without a thrust model);
    rates_sp_frd_rad_s: body-rate setpoint for PX4's rate loop [rad/s];
    R_d: desired attitude body FRD -> NED (q_d_wxyz as quaternion);
    omega_d_rad_s / omega_d_dot_rad_s2: desired angular velocity [rad/s] and its rate
    [rad/s^2] in the desired body frame;
    force_des_ned_n: desired thrust force vector A [N NED]; e_v [m/s NED], e_I [m NED],
    e_R [rad body], e_Omega [rad/s body], e_RI [rad s body]: errors and integrator states.
    """

    thrust_n: float
    moment_frd_nm: np.ndarray
    thrust_norm: float | None
    rates_sp_frd_rad_s: np.ndarray
    R_d: np.ndarray
    omega_d_rad_s: np.ndarray
    omega_d_dot_rad_s2: np.ndarray
    force_des_ned_n: np.ndarray
    e_v: np.ndarray
    e_I: np.ndarray
    e_R: np.ndarray
    e_Omega: np.ndarray
    e_RI: np.ndarray

    @property
    def q_d_wxyz(self) -> np.ndarray:
        """Desired attitude as a quaternion (w, x, y, z), body FRD -> NED."""
        return rot_to_quat(self.R_d)


def desired_attitude(force_des_ned_n: np.ndarray, yaw_rad: float) -> np.ndarray:
    """R_d (body FRD -> NED) whose -b3 points along the desired thrust force, headed yaw_rad.

    Shortest tilt from level composed with the heading; for a force pointing straight down
    (or a zero force) the module docstring says what is returned.
    """
    force = np.asarray(force_des_ned_n, dtype=float)
    norm = math.sqrt(float(force @ force))
    heading = rot_z(yaw_rad)
    if norm < _MIN_FORCE_N:
        return heading
    b3d = -force / norm
    try:
        tilt = shortest_rotation(E3, b3d)
    except ValueError:
        return heading @ rot_x(math.pi)
    return tilt @ heading


def _cap(v: np.ndarray, max_norm: float) -> np.ndarray:
    n = math.sqrt(float(v @ v))
    return v * (max_norm / n) if n > max_norm else v


def _as_vec3(name: str, value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {np.asarray(value).tolist()}")
    return arr


class GeometricVelocityController:
    """Thesis eq. 3.5 velocity tracker with integrators; holds the integrator and filter state.

    inertial: mass_kg and inertia_kg_m2 (3x3, body FRD) of the vehicle; gains: eq. 3.5 gains
    and limits; thrust_model: for the normalised thrust output (None -> thrust_norm None);
    max_gap_s: a step longer than this restarts the Omega_d estimate.
    """

    def __init__(
        self,
        inertial: InertialLike,
        gains: GeometricGains,
        thrust_model: ThrustModel | None = None,
        max_gap_s: float = 0.1,
    ) -> None:
        mass = float(inertial.mass_kg)
        inertia = np.asarray(inertial.inertia_kg_m2, dtype=float)
        if not (math.isfinite(mass) and mass > 0.0):
            raise ValueError(f"mass_kg must be finite and > 0, got {inertial.mass_kg!r}")
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise ValueError("inertia_kg_m2 must be a finite 3x3 matrix (or its 3 diagonal terms)")
        if not np.all(np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) > 0.0):
            raise ValueError("inertia_kg_m2 must be symmetric positive definite")
        if not (math.isfinite(max_gap_s) and max_gap_s > 0.0):
            raise ValueError(f"max_gap_s must be finite and > 0, got {max_gap_s!r}")
        self.mass_kg = mass
        self.inertia_kg_m2 = inertia
        self.gains = gains
        self.thrust_model = thrust_model
        self.max_gap_s = float(max_gap_s)
        g = gains
        self._k_v = np.array([g.k_v, g.k_v, g.k_vz])
        self._k_i = np.array([g.k_I, g.k_I, g.k_Iz])
        self._i_v_max = np.array([g.i_v_max_m, g.i_v_max_m, g.i_vz_max_m])
        self._k_r = np.array([g.k_R, g.k_R, g.k_Rz])
        self._k_omega = np.array([g.k_Omega, g.k_Omega, g.k_Omegaz])
        self._k_ri = np.array([g.k_RI, g.k_RI, g.k_RIz])
        self._i_r_max = np.array([g.i_R_max_rad_s, g.i_R_max_rad_s, g.i_Rz_max_rad_s])
        self._tau_s = 1.0 / (2.0 * math.pi * g.omega_d_cutoff_hz)
        self._omega_d_max = g.omega_d_max_rad_s
        self._omega_d_dot_max = g.omega_d_dot_max_rad_s2
        self.reset()

    @classmethod
    def from_spec(cls, spec: VehicleSpec, gains: GeometricGains) -> GeometricVelocityController:
        """Controller for a vehicle spec, with its thrust curve."""
        return cls(spec, gains, ThrustModel.from_spec(spec))

    def reset(self) -> None:
        """Zero the integrators and restart the Omega_d estimate and the held heading."""
        self._e_i = np.zeros(3)
        self._e_ri = np.zeros(3)
        self._r_d_prev: np.ndarray | None = None
        self._omega_d = np.zeros(3)
        self._omega_d_dot = np.zeros(3)
        self._b3d_prev = E3.copy()
        self._yaw_hold: float | None = None

    @property
    def integrators(self) -> tuple[np.ndarray, np.ndarray]:
        """Current (e_I [m NED], e_RI [rad s body]) integrator states (copies)."""
        return self._e_i.copy(), self._e_ri.copy()

    def update(
        self,
        dt_s: float,
        vel_ned_m_s: np.ndarray,
        R_body_to_ned: np.ndarray,
        omega_frd_rad_s: np.ndarray,
        vel_des_ned_m_s: np.ndarray,
        acc_ff_ned_m_s2: np.ndarray | None = None,
        yaw_des_rad: float | None = None,
    ) -> GeometricOutput:
        """One step: state (velocity [m/s NED], attitude, body rates [rad/s FRD]) and the
        desired velocity [m/s NED], optional feed-forward acceleration [m/s^2 NED] and desired
        heading [rad] (None: hold the heading the vehicle had when it first became unset).
        """
        dt = float(dt_s)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt_s must be finite and > 0, got {dt_s!r}")
        v = _as_vec3("vel_ned_m_s", vel_ned_m_s)
        omega = _as_vec3("omega_frd_rad_s", omega_frd_rad_s)
        v_d = _as_vec3("vel_des_ned_m_s", vel_des_ned_m_s)
        a_ff = (
            np.zeros(3) if acc_ff_ned_m_s2 is None else _as_vec3("acc_ff_ned_m_s2", acc_ff_ned_m_s2)
        )
        r = np.asarray(R_body_to_ned, dtype=float)
        if (
            r.shape != (3, 3)
            or not np.all(np.isfinite(r))
            or float(np.abs(r.T @ r - _EYE3).max()) > _ROTATION_TOL
            or det3(r) < 0.0
        ):
            raise ValueError("R_body_to_ned must be a 3x3 rotation matrix (orthonormal, det +1)")
        if yaw_des_rad is None:
            if self._yaw_hold is None:
                self._yaw_hold = yaw_of(r)
            yaw_d = self._yaw_hold
        else:
            yaw_d = float(yaw_des_rad)
            if not math.isfinite(yaw_d):
                raise ValueError(f"yaw_des_rad must be finite or None, got {yaw_des_rad!r}")

        # Translational part: desired thrust force and its projection on the body axis.
        e_v = v - v_d
        self._e_i = np.clip(self._e_i + e_v * dt, -self._i_v_max, self._i_v_max)
        force = -self._k_v * e_v - self._k_i * self._e_i - self.mass_kg * GRAVITY_M_S2 * E3
        force = force + self.mass_kg * a_ff
        thrust_n = max(0.0, -float(force @ r[:, 2]))

        # Desired attitude and its angular velocity.
        force_norm = math.sqrt(float(force @ force))
        if force_norm < _MIN_FORCE_N:
            force_dir = -self._b3d_prev
        else:
            force_dir = force
            self._b3d_prev = -force / force_norm
        r_d = desired_attitude(force_dir, yaw_d)
        self._update_omega_d(r_d, dt)
        omega_d, omega_d_dot = self._omega_d, self._omega_d_dot

        # Rotational part (eq. 3.5).
        rt_rd = r.T @ r_d
        e_r = 0.5 * vee(r_d.T @ r - rt_rd)
        omega_d_body = rt_rd @ omega_d
        e_omega = omega - omega_d_body
        self._e_ri = np.clip(self._e_ri + e_r * dt, -self._i_r_max, self._i_r_max)
        j = self.inertia_kg_m2
        moment = (
            -self._k_r * e_r
            - self._k_omega * e_omega
            - self._k_ri * self._e_ri
            + cross3(omega, j @ omega)
            - j @ (hat(omega) @ omega_d_body - rt_rd @ omega_d_dot)
        )
        rates_sp = omega_d_body - (self._k_r * e_r + self._k_ri * self._e_ri) / self._k_omega
        thrust_norm = None if self.thrust_model is None else self.thrust_model.n_to_norm(thrust_n)
        return GeometricOutput(
            thrust_n=thrust_n,
            moment_frd_nm=moment,
            thrust_norm=thrust_norm,
            rates_sp_frd_rad_s=rates_sp,
            R_d=r_d,
            omega_d_rad_s=omega_d.copy(),
            omega_d_dot_rad_s2=omega_d_dot.copy(),
            force_des_ned_n=force,
            e_v=e_v,
            e_I=self._e_i.copy(),
            e_R=e_r,
            e_Omega=e_omega,
            e_RI=self._e_ri.copy(),
        )

    def _update_omega_d(self, r_d: np.ndarray, dt: float) -> None:
        if self._r_d_prev is None or dt > self.max_gap_s:
            self._omega_d = np.zeros(3)
            self._omega_d_dot = np.zeros(3)
        else:
            alpha = dt / (dt + self._tau_s)
            raw = log_so3(self._r_d_prev.T @ r_d) / dt
            omega_prev = self._omega_d
            self._omega_d = _cap(omega_prev + alpha * (raw - omega_prev), self._omega_d_max)
            raw_dot = (self._omega_d - omega_prev) / dt
            self._omega_d_dot = _cap(
                self._omega_d_dot + alpha * (raw_dot - self._omega_d_dot), self._omega_d_dot_max
            )
        self._r_d_prev = r_d
