"""PX4's multicopter PositionControl: per-axis setpoints (NaN = not controlled) -> thrust vector.

Behaviour (as PX4's PositionControl documents and tests it; written here from that):

- inputs per axis: position, velocity and acceleration setpoints, each may be NaN; the update
  is valid only when every axis has at least one of them, x and y come in pairs (the same
  kinds set on both), and the states that the set kinds need are finite (position where a
  position is set, velocity and its derivative wherever a velocity is controlled);
- position P -> velocity setpoint (added to the velocity feed-forward, NaN-aware), horizontal
  norm limited with the position correction first (`constrain_xy`), vertical within
  [-vel_max_up, vel_max_down];
- velocity PID in acceleration units (D on the velocity derivative state) added to the
  acceleration feed-forward;
- acceleration -> thrust: body z from (-ax, -ay, g), tilt limited, vertical thrust from the
  hover thrust (az * hover / g - hover), the collective at least thr_min along body z;
- vertical priority with a horizontal margin, collective <= thr_max; the vertical integrator
  frozen while at a thrust limit in the pushing direction; horizontal tracking anti-reset
  windup (gain 2 / P) towards the achievable acceleration; |vertical integral| <= g;
- `update_hover_thrust` moves the vertical integral so the output thrust stays continuous;
- an invalid update changes nothing (no integration) and returns False; `failsafe_setpoint`
  gives the setpoint PX4's position module then flies.

Frames: NED [m, m/s, m/s^2], thrust normalised (1 = full collective). Pure: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sim_bridge.control.control_math import constrain_xy, limit_tilt, thrust_to_attitude

GRAVITY_M_S2 = 9.80665
NAN = float("nan")
is_finite = math.isfinite  # setpoint components are floats here (None becomes NaN in `of`)


def add_if_not_nan(a: float, b: float) -> float:
    """a + b with a NaN summand counting as absent (ControlMath addIfNotNan)."""
    if not is_finite(b):
        return a
    if not is_finite(a):
        return b
    return a + b
Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def _vec(v) -> list[float]:
    if v is None:
        return [NAN, NAN, NAN]
    return [NAN if c is None else float(c) for c in v]


@dataclass
class TrajectorySetpoint:
    """PX4's trajectory_setpoint: any component NaN (or None) means "not set"."""

    position: list[float] = field(default_factory=lambda: [NAN, NAN, NAN])
    velocity: list[float] = field(default_factory=lambda: [NAN, NAN, NAN])
    acceleration: list[float] = field(default_factory=lambda: [NAN, NAN, NAN])
    yaw: float = NAN
    yawspeed: float = NAN

    @classmethod
    def of(cls, position=None, velocity=None, acceleration=None, yaw: float = NAN,
           yawspeed: float = NAN) -> TrajectorySetpoint:
        """Setpoint from optional 3-vectors (None or NaN components are "not set")."""
        return cls(_vec(position), _vec(velocity), _vec(acceleration),
                   NAN if yaw is None else float(yaw),
                   NAN if yawspeed is None else float(yawspeed))


@dataclass
class ControlStates:
    """Vehicle state the controller runs on (NED); acceleration is the velocity derivative
    used by the D term."""

    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    acceleration: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw: float = 0.0


@dataclass
class LocalPositionSetpoint:
    """What the controller used and produced (PX4's vehicle_local_position_setpoint)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    acceleration: Vec = (0.0, 0.0, 0.0)
    thrust: Vec = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    yawspeed: float = 0.0


@dataclass
class AttitudeSetpoint:
    """Attitude setpoint quaternion (w, x, y, z), body thrust and yaw feed-forward."""

    q_d: Quat = (1.0, 0.0, 0.0, 0.0)
    thrust_body: Vec = (0.0, 0.0, 0.0)
    yaw_sp_move_rate: float = 0.0
    reset_integral: bool = False


def failsafe_setpoint(states: ControlStates) -> TrajectorySetpoint:
    """The setpoint PX4's position module flies when the controller rejects its input: stop
    horizontally (or zero horizontal acceleration without a velocity estimate), hold the
    vertical speed at zero, or without a vertical velocity descend slightly below hover."""
    sp = TrajectorySetpoint()
    v = states.velocity
    if math.isfinite(v[0]) and math.isfinite(v[1]):
        sp.velocity[0] = sp.velocity[1] = 0.0
    else:
        sp.acceleration[0] = sp.acceleration[1] = 0.0
    if math.isfinite(v[2]):
        sp.velocity[2] = 0.0
    else:
        sp.acceleration[2] = 0.3
    return sp


class PositionControl:
    """PX4's position/velocity/acceleration controller for one vehicle (state + gains)."""

    def __init__(self) -> None:
        self.pos_p: Vec = (0.0, 0.0, 0.0)
        self.vel_p: Vec = (0.0, 0.0, 0.0)
        self.vel_i: Vec = (0.0, 0.0, 0.0)
        self.vel_d: Vec = (0.0, 0.0, 0.0)
        self.vel_max_xy = 0.0
        self.vel_max_up = 0.0
        self.vel_max_down = 0.0
        self.thr_min = 0.0
        self.thr_max = 0.0
        self.thr_xy_margin = 0.0
        self.tilt_max_rad = 0.0
        self.hover_thrust = 0.0
        self.states = ControlStates()
        self.input = TrajectorySetpoint()
        self.reset()

    # -- configuration (PX4's setters) --------------------------------------------------
    def set_position_gains(self, p: Vec) -> None:
        self.pos_p = tuple(p)

    def set_velocity_gains(self, p: Vec, i: Vec, d: Vec) -> None:
        self.vel_p, self.vel_i, self.vel_d = tuple(p), tuple(i), tuple(d)

    def set_velocity_limits(self, xy: float, up: float, down: float) -> None:
        self.vel_max_xy, self.vel_max_up, self.vel_max_down = xy, up, down

    def set_thrust_limits(self, thr_min: float, thr_max: float) -> None:
        # PX4 keeps a small minimum so the attitude stays defined
        self.thr_min, self.thr_max = max(thr_min, 10e-4), thr_max

    def set_horizontal_thrust_margin(self, margin: float) -> None:
        self.thr_xy_margin = margin

    def set_tilt_limit(self, tilt_rad: float) -> None:
        self.tilt_max_rad = tilt_rad

    def set_hover_thrust(self, hover: float) -> None:
        self.hover_thrust = min(max(hover, 0.1), 0.9)

    def update_hover_thrust(self, hover_new: float) -> None:
        """Change the hover thrust keeping the vertical thrust continuous (integral shifted)."""
        old = self.hover_thrust
        self.set_hover_thrust(hover_new)
        new = self.hover_thrust
        az = self.acc_sp[2] if is_finite(self.acc_sp[2]) else 0.0
        self.vel_int[2] += (az - GRAVITY_M_S2) * old / new + GRAVITY_M_S2 - az

    def set_state(self, states: ControlStates) -> None:
        self.states = states

    def set_input_setpoint(self, sp: TrajectorySetpoint) -> None:
        self.input = sp

    def reset(self) -> None:
        """Zero the integrators and outputs (PX4's resetIntegral plus fresh outputs)."""
        self.vel_int = [0.0, 0.0, 0.0]
        self.pos_sp: list[float] = [0.0, 0.0, 0.0]
        self.vel_sp: list[float] = [0.0, 0.0, 0.0]
        self.acc_sp: list[float] = [0.0, 0.0, 0.0]
        self.thr_sp: Vec = (0.0, 0.0, 0.0)
        self.yaw_sp = 0.0
        self.yawspeed_sp = 0.0

    def reset_integral(self) -> None:
        self.vel_int = [0.0, 0.0, 0.0]

    # -- validity -----------------------------------------------------------------------
    def input_valid(self) -> bool:
        """PX4's rule: one setpoint kind per axis at least, xy in pairs, needed states finite."""
        sp, st = self.input, self.states
        kinds = [tuple(is_finite(v[i]) for v in (sp.position, sp.velocity, sp.acceleration))
                 for i in range(3)]
        if not all(any(k) for k in kinds) or kinds[0] != kinds[1]:
            return False
        for i in range(3):
            has_pos, has_vel, _ = kinds[i]
            if has_pos and not math.isfinite(st.position[i]):
                return False
            if (has_pos or has_vel) and not (math.isfinite(st.velocity[i])
                                            and math.isfinite(st.acceleration[i])):
                return False
        return True

    # -- the update -----------------------------------------------------------------------
    def update(self, dt_s: float) -> bool:
        """Run position, velocity and acceleration control once; False (and no change) when
        the input or the state is invalid."""
        if not self.input_valid():
            return False
        sp, st = self.input, self.states
        self.pos_sp = list(sp.position)
        self.yaw_sp = sp.yaw if is_finite(sp.yaw) else st.yaw
        self.yawspeed_sp = sp.yawspeed if is_finite(sp.yawspeed) else 0.0
        self._position_control()
        ok = self._velocity_control(dt_s)
        return ok

    def _position_control(self) -> None:
        sp, st = self.input, self.states
        corr = [self.pos_p[i] * (sp.position[i] - st.position[i])
                if is_finite(sp.position[i]) else NAN for i in range(3)]
        vel = [add_if_not_nan(sp.velocity[i], corr[i]) for i in range(3)]
        c0 = corr[0] if is_finite(corr[0]) else 0.0
        c1 = corr[1] if is_finite(corr[1]) else 0.0
        if is_finite(vel[0]) and is_finite(vel[1]):
            vel[0], vel[1] = constrain_xy((c0, c1), (vel[0] - c0, vel[1] - c1),
                                          self.vel_max_xy)
        if is_finite(vel[2]):
            vel[2] = min(max(vel[2], -self.vel_max_up), self.vel_max_down)
        self.vel_sp = vel

    def _velocity_control(self, dt_s: float) -> bool:
        sp, st = self.input, self.states
        vel_sp = self.vel_sp
        err = [vel_sp[i] - st.velocity[i] if is_finite(vel_sp[i]) else 0.0 for i in range(3)]
        acc = list(sp.acceleration)
        for i in range(3):
            if is_finite(vel_sp[i]):
                pid = (self.vel_p[i] * err[i] + self.vel_int[i]
                       - self.vel_d[i] * st.acceleration[i])
                acc[i] = add_if_not_nan(acc[i], pid)
        ax, ay, az = acc
        self.acc_sp = acc
        hover = self.hover_thrust
        # acceleration -> thrust, horizontal and vertical decoupled
        n = math.sqrt(ax * ax + ay * ay + GRAVITY_M_S2 * GRAVITY_M_S2)
        bz = limit_tilt((-ax / n, -ay / n, GRAVITY_M_S2 / n), (0.0, 0.0, 1.0),
                        self.tilt_max_rad)
        thrust_ned_z = az * (hover / GRAVITY_M_S2) - hover
        collective = min(thrust_ned_z / bz[2], -self.thr_min)
        tx, ty, tz = bz[0] * collective, bz[1] * collective, bz[2] * collective

        # vertical anti-windup at the thrust limits
        if (tz >= -self.thr_min and err[2] >= 0.0) or (tz <= -self.thr_max and err[2] <= 0.0):
            err[2] = 0.0
        # vertical priority keeping a horizontal margin
        txy = math.hypot(tx, ty)
        thr_max2 = self.thr_max * self.thr_max
        margin = min(txy, self.thr_xy_margin)
        tz = max(tz, -math.sqrt(max(thr_max2 - margin * margin, 0.0)))
        txy_max = math.sqrt(max(thr_max2 - tz * tz, 0.0))
        if txy > txy_max and txy > 0.0:
            tx, ty = tx / txy * txy_max, ty / txy * txy_max
        # horizontal tracking anti-reset windup towards the achievable acceleration
        scale = GRAVITY_M_S2 / hover
        px, py = tx * scale, ty * scale
        if ax * ax + ay * ay > px * px + py * py:
            arw = 2.0 / self.vel_p[0] if self.vel_p[0] > 0.0 else 0.0
            err[0] -= arw * (ax - px)
            err[1] -= arw * (ay - py)
        vi = self.vel_int
        for i in range(3):
            if is_finite(vel_sp[i]):
                vi[i] += self.vel_i[i] * err[i] * dt_s
        vi[2] = min(max(vi[2], -GRAVITY_M_S2), GRAVITY_M_S2)
        self.thr_sp = (tx, ty, tz)
        return all(math.isfinite(v) for v in (ax, ay, az, tx, ty, tz))

    # -- outputs --------------------------------------------------------------------------
    def local_position_setpoint(self) -> LocalPositionSetpoint:
        p, v = self.pos_sp, self.vel_sp
        return LocalPositionSetpoint(p[0], p[1], p[2], v[0], v[1], v[2], tuple(self.acc_sp),
                                     self.thr_sp, self.yaw_sp, self.yawspeed_sp)

    def attitude_setpoint(self) -> AttitudeSetpoint:
        q, thrust_body = thrust_to_attitude(self.thr_sp, self.yaw_sp)
        return AttitudeSetpoint(q, thrust_body, self.yawspeed_sp)
