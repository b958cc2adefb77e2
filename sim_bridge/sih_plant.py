"""PX4's SIH multirotor equations as a second physics plant: the reference our airframe is
checked against where no PX4 SITL can be run here.

PX4's Simulator-In-Hardware (`src/modules/simulation/simulator_sih/sih.cpp`, the multirotor
branch of `generate_force_and_torques` and `equations_of_motion`) models a multirotor as:

- each motor's normalised command u_i lagged by a first-order filter,
  u += dt / T_TAU (u_sp - u) (forward Euler, as SIH writes it);
- rotor thrust T_MAX u|u| along body -z, roll/pitch moments from the rotor positions, yaw
  reaction Q_MAX u|u| with the rotor's spin;
- aerodynamics: a first-order drag -KDV v_air on the air-relative velocity (earth frame,
  the same on every axis) and a first-order angular damper -KDW w;
- rigid body: forward-Euler velocity, trapezoidal position, the attitude rotated by the
  axis-angle w dt each step, Euler's equation with the gyroscopic term, body rates limited
  to 6 pi rad/s; a "fake ground" that cancels the forces pushing the vehicle below its start
  altitude.

Here it is written from that behaviour for the vehicle's own spec (airframe.spec): the same
mass, inertia, rotor positions, spins, maximum thrust and yaw moment per newton, and motor time
constants (tau_up when spinning up, tau_down when spinning down, as the spec's motors; SIH has
one SIH_T_TAU), on a flat Earth (SIH's Coriolis and transport-rate terms are below 1e-4 m/s^2
at these speeds). `kdv_n_per_m_s` is the one number that is not the spec's: SIH has no rotor
drag or body drag area, so the caller states the linear drag (`secant_drag_n_per_m_s` gives
the airframe's drag at one air speed as SIH's law). No axial-inflow thrust loss, no lift from
a tilted rotor plane: what SIH does not model, this plant does not either.

`SihPlant` has the interface `SimCore` steps (the subset of `JSBSimHexa` it uses), so the same
PX4 cascade flies either plant (`SimCore(..., plant=sih_plant_factory(v))`). Frames: local NED
about the start point, body FRD. Pure: no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from airframe.spec import GRAVITY_M_S2, VehicleSpec
from contract.frames import quat_dcm_z, quat_mul

# builds a plant (JSBSimHexa, SihPlant: what SimCore steps) from (spec, physics_hz)
PlantFactory = Callable[[VehicleSpec, float], Any]

# SIH limits the body rates to 6 pi rad/s (equations_of_motion)
_MAX_RATE_RAD_S = 6.0 * math.pi
# SIH's first-order angular damper default, SIH_KDW [N m/(rad/s)]
SIH_KDW_DEFAULT = 0.025


def secant_drag_n_per_m_s(spec: VehicleSpec, air_speed_m_s: float) -> float:
    """The airframe's horizontal drag at `air_speed_m_s` and hover rotor speed, level, as
    SIH's linear law F = -KDV v [N/(m/s)]: the rotor drag linearised at hover rotor speed plus
    the body's quadratic drag along body x at that speed (F / v at that speed)."""
    return spec.drag_coeff_n_per_m_s + spec.quad_drag * abs(air_speed_m_s)


def sih_plant_factory(drag_at_m_s: float) -> PlantFactory:
    """A `SimCore(plant=...)` factory: SIH's equations for the vehicle, with KDV the
    airframe's drag at `drag_at_m_s` of air speed (`secant_drag_n_per_m_s`)."""
    def build(spec: VehicleSpec, physics_hz: float) -> SihPlant:
        return SihPlant(spec, physics_hz, kdv_n_per_m_s=secant_drag_n_per_m_s(spec, drag_at_m_s))
    return build


class SihPlant:
    """PX4 SIH's multirotor equations for one vehicle spec, stepped at `physics_hz`.

    step() takes per-rotor thrust commands [N] like `JSBSimHexa.step`; the command maps to
    SIH's normalised u = sqrt(T / T_MAX) (thrust T_MAX u^2), so a steady command gives the
    thrust asked for.
    """

    def __init__(self, spec: VehicleSpec, physics_hz: float = 400.0,
                 kdv_n_per_m_s: float = 1.0, kdw_n_m_per_rad_s: float = SIH_KDW_DEFAULT,
                 pos_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 vel_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)):
        """kdv: SIH_KDV [N/(m/s)]; kdw: SIH_KDW [N m/(rad/s)]; pos/vel: the initial state
        (local NED [m], [m/s]; the fake ground is at z = 0, the start altitude)."""
        self.spec = spec
        self.dt_s = 1.0 / float(physics_hz)
        self.kdv_n_per_m_s = float(kdv_n_per_m_s)
        self.kdw_n_m_per_rad_s = float(kdw_n_m_per_rad_s)
        self._mass = spec.mass_kg
        inertia = spec.inertia_kg_m2
        self._inertia = [[float(inertia[i][j]) for j in range(3)] for i in range(3)]
        self._inertia_inv = _inverse3(self._inertia)
        self._t_max = spec.max_thrust_n
        self._rotors = [(r.x_m, r.y_m, spec.km_m * r.spin) for r in spec.rotors]
        self._k_up = self.dt_s / spec.tau_up_s
        self._k_down = self.dt_s / spec.tau_down_s
        n = len(spec.rotors)
        self._u = [0.0] * n
        self.rotor_thrust_n = [0.0] * n
        self.rotor_speed_rad_s = [0.0] * n
        self.t_s = 0.0
        self._pos = tuple(float(c) for c in pos_ned_m)
        self._vel = tuple(float(c) for c in vel_ned_m_s)
        self._q = (1.0, 0.0, 0.0, 0.0)
        self._w = (0.0, 0.0, 0.0)
        self._wind = (0.0, 0.0, 0.0)
        self._grounded = self._pos[2] >= 0.0

    # -- stepping
    def step(self, thrust_cmd_n: list[float]) -> None:
        """Advance one physics step with per-rotor thrust commands [N] (u clipped to [0, 1])."""
        dt = self.dt_s
        t_max = self._t_max
        u = self._u
        fz = 0.0
        mx = my = mz = 0.0
        w_max = self.spec.max_rotor_speed_rad_s
        for i, (c, (rx, ry, yaw_gain)) in enumerate(zip(thrust_cmd_n, self._rotors,
                                                        strict=True)):
            u_sp = math.sqrt(c / t_max) if c > 0.0 else 0.0
            u_sp = 1.0 if u_sp > 1.0 else u_sp
            ui = u[i]
            ui += (self._k_up if u_sp > ui else self._k_down) * (u_sp - ui)
            u[i] = ui
            thrust = t_max * ui * abs(ui)
            self.rotor_thrust_n[i] = thrust
            self.rotor_speed_rad_s[i] = ui * w_max
            fz -= thrust
            # r x (0, 0, -T) = (-ry T, rx T, 0), plus the yaw reaction
            mx -= ry * thrust
            my += rx * thrust
            mz += yaw_gain * thrust
        q = self._q
        vel = self._vel
        kdv = self.kdv_n_per_m_s
        wind = self._wind
        bz = quat_dcm_z(q)  # the thrust (0, 0, fz) in body FRD, expressed in NED
        fn, fe, fd = bz[0] * fz, bz[1] * fz, bz[2] * fz
        m = self._mass
        fn -= kdv * (vel[0] - wind[0])
        fe -= kdv * (vel[1] - wind[1])
        fd -= kdv * (vel[2] - wind[2]) - m * GRAVITY_M_S2
        # SIH's fake ground: below the start altitude, nothing pushes further down
        if self._pos[2] > 0.0 and fd > 0.0:
            if not self._grounded:
                fn, fe, fd = (-vel[0] / dt * m, -vel[1] / dt * m, -vel[2] / dt * m)
            else:
                fn = fe = fd = 0.0
            self._grounded = True
        else:
            self._grounded = False
        new_vel = (vel[0] + fn / m * dt, vel[1] + fe / m * dt, vel[2] + fd / m * dt)
        p = self._pos
        self._pos = (p[0] + 0.5 * (vel[0] + new_vel[0]) * dt,
                     p[1] + 0.5 * (vel[1] + new_vel[1]) * dt,
                     p[2] + 0.5 * (vel[2] + new_vel[2]) * dt)
        self._vel = new_vel
        w = self._w
        wn = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        if wn > 0.0:
            half = 0.5 * wn * dt
            s = math.sin(half) / wn
            q = quat_mul(q, (math.cos(half), w[0] * s, w[1] * s, w[2] * s))
            qn = math.sqrt(sum(c * c for c in q))
            self._q = (q[0] / qn, q[1] / qn, q[2] / qn, q[3] / qn)
        kdw = self.kdw_n_m_per_rad_s
        inertia, inv = self._inertia, self._inertia_inv
        iw = [sum(inertia[r][c] * w[c] for c in range(3)) for r in range(3)]
        gyro = (w[1] * iw[2] - w[2] * iw[1], w[2] * iw[0] - w[0] * iw[2],
                w[0] * iw[1] - w[1] * iw[0])
        moment = (mx - kdw * w[0] - gyro[0], my - kdw * w[1] - gyro[1],
                  mz - kdw * w[2] - gyro[2])
        w_dot = [sum(inv[r][c] * moment[c] for c in range(3)) for r in range(3)]
        self._w = tuple(max(-_MAX_RATE_RAD_S, min(_MAX_RATE_RAD_S, w[i] + w_dot[i] * dt))
                        for i in range(3))
        self.t_s += dt

    def set_wind_ned(self, n_m_s: float, e_m_s: float, d_m_s: float) -> None:
        """Air velocity in local NED [m/s] (where the air goes)."""
        self._wind = (float(n_m_s), float(e_m_s), float(d_m_s))

    # -- state (the JSBSimHexa subset SimCore reads)
    @property
    def axial_thrust_factor(self) -> float:
        """SIH has no axial-inflow thrust loss: always 1."""
        return 1.0

    def rates_frd(self) -> tuple[float, float, float]:
        """Body rates p, q, r [rad/s]."""
        return self._w

    def euler_rad(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw [rad] (ZYX, body FRD relative to local NED)."""
        w, x, y, z = self._q
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return (roll, pitch, yaw)

    def position_ned_m(self) -> tuple[float, float, float]:
        """Position in local NED about the start point [m]."""
        return self._pos

    def velocity_ned_m_s(self) -> tuple[float, float, float]:
        """Velocity relative to the ground in local NED [m/s]."""
        return self._vel

    def contacts_wow(self) -> list[bool]:
        """SIH's fake ground as the one contact."""
        return [self._grounded]

    def on_ground(self) -> bool:
        """True while SIH's fake ground holds the vehicle."""
        return self._grounded


def _inverse3(m: list[list[float]]) -> list[list[float]]:
    a, b, c = m[0]
    d, e, f = m[1]
    g, h, i = m[2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if abs(det) < 1e-15:
        raise ValueError("inertia matrix is singular")
    return [[(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det],
            [(f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det],
            [(d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det]]
