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
- `update_hover_thrust` moves the vertical integral by (new - old) g / new (PX4's shift: the
  thrust stays continuous at zero vertical acceleration setpoint);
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
_NAN3 = (NAN, NAN, NAN)  # "not set" on every axis (read only)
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
    if len(v) == 3:
        a, b, c = v
        return [NAN if a is None else float(a), NAN if b is None else float(b),
                NAN if c is None else float(c)]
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
        # PX4 HOVER_THRUST_MIN/MAX: min(max(hover, 0.05), 0.9) as the builtins compare
        h = 0.05 if hover < 0.05 else hover
        self.hover_thrust = 0.9 if h > 0.9 else h

    def update_hover_thrust(self, hover_new: float) -> None:
        """Take a new hover thrust, moving the vertical integral by (new - old) g / new as
        PX4's updateHoverThrust does: the output thrust stays the same where the vertical
        acceleration setpoint is zero (PX4 PositionControl.cpp); elsewhere it moves by
        acc_sp_z (new - old) / g."""
        self.vel_int[2] += (hover_new - self.hover_thrust) * (GRAVITY_M_S2 / hover_new)
        self.set_hover_thrust(hover_new)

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
        """PX4's rule: one setpoint kind per axis at least, xy in pairs, needed states finite.

        (Written out per axis: this runs at the outer-loop rate.)"""
        sp, st = self.input, self.states
        isf = is_finite
        pos, vel, acc = sp.position, sp.velocity, sp.acceleration
        p0, p1, p2 = isf(pos[0]), isf(pos[1]), isf(pos[2])
        v0, v1, v2 = isf(vel[0]), isf(vel[1]), isf(vel[2])
        a0, a1, a2 = isf(acc[0]), isf(acc[1]), isf(acc[2])
        if not ((p0 or v0 or a0) and (p1 or v1 or a1) and (p2 or v2 or a2)):
            return False
        if p0 != p1 or v0 != v1 or a0 != a1:
            return False
        spos, svel, sacc = st.position, st.velocity, st.acceleration
        for has_pos, has_vel, i in ((p0, v0, 0), (p1, v1, 1), (p2, v2, 2)):
            if has_pos and not isf(spos[i]):
                return False
            if (has_pos or has_vel) and not (isf(svel[i]) and isf(sacc[i])):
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

    def update_checked(self, dt_s: float, pos_sp: list[float] | None,
                       vel_sp: list[float] | None, yaw: float) -> bool:
        """`set_input_setpoint(TrajectorySetpoint.of(pos_sp, vel_sp, None, yaw))` then
        `update(dt_s)`, for an input the caller has already found valid: pos_sp and vel_sp
        each None or three finite floats (not both None), no acceleration setpoint, and the
        states finite where PX4's check needs them (position if pos_sp is given; velocity and
        its derivative). The cascade's per-tick path.

        `_position_control` and the head of `_velocity_control` written out for finite
        values (no "not set" axis to skip: the same operations in the same order, without
        the NaN checks), the thrust and integrator tail (`_acc_to_thrust`) shared; should a
        sum come out non-finite (overflow) the plain methods run instead. So the results are
        the same bits as `update`'s (tests/test_sim_perf_equivalence.py); `input` is left as
        it was (only `update` reads it)."""
        isf = is_finite
        psp = pos_sp if pos_sp is not None else [NAN, NAN, NAN]
        self.pos_sp = list(psp)
        st = self.states
        self.yaw_sp = yaw if isf(yaw) else st.yaw
        self.yawspeed_sp = 0.0
        if pos_sp is not None:
            kp, pst = self.pos_p, st.position
            c0 = kp[0] * (pos_sp[0] - pst[0])
            c1 = kp[1] * (pos_sp[1] - pst[1])
            c2 = kp[2] * (pos_sp[2] - pst[2])
            if vel_sp is not None:
                v0, v1, v2 = vel_sp[0] + c0, vel_sp[1] + c1, vel_sp[2] + c2
            else:
                v0, v1, v2 = c0, c1, c2
            ok = isf(c0 + c1 + c2)
        else:
            v0, v1, v2 = vel_sp
            c0 = c1 = 0.0
            ok = True
        if ok and isf(v0 + v1 + v2):
            v0, v1 = constrain_xy((c0, c1), (v0 - c0, v1 - c1), self.vel_max_xy)
            lo, hi = -self.vel_max_up, self.vel_max_down
            v2 = lo if lo > v2 else v2  # min(max(v2, lo), hi), as the builtins compare
            v2 = hi if hi < v2 else v2
            self.vel_sp = [v0, v1, v2]
            vel, vacc = st.velocity, st.acceleration
            kp, kd, vi = self.vel_p, self.vel_d, self.vel_int
            e0, e1, e2 = v0 - vel[0], v1 - vel[1], v2 - vel[2]
            ax = kp[0] * e0 + vi[0] - kd[0] * vacc[0]
            ay = kp[1] * e1 + vi[1] - kd[1] * vacc[1]
            az = kp[2] * e2 + vi[2] - kd[2] * vacc[2]
            if isf(ax + ay + az):
                return self._acc_to_thrust(dt_s, ax, ay, az, e0, e1, e2, True, True, True)
        self._position_control(psp, vel_sp if vel_sp is not None else _NAN3)
        return self._velocity_control(dt_s, _NAN3)

    def _position_control(self, psp: list[float] | None = None,
                          vff: list[float] | None = None) -> None:
        """Position P -> `vel_sp`, on the input's setpoint (or the given psp / vff)."""
        st = self.states
        isf = is_finite
        kp = self.pos_p
        if psp is None:
            psp, vff = self.input.position, self.input.velocity
        pst = st.position
        # position P correction (NaN where no position is set), added NaN-aware to the
        # velocity feed-forward (add_if_not_nan written out per axis)
        c0 = kp[0] * (psp[0] - pst[0]) if isf(psp[0]) else NAN
        c1 = kp[1] * (psp[1] - pst[1]) if isf(psp[1]) else NAN
        c2 = kp[2] * (psp[2] - pst[2]) if isf(psp[2]) else NAN
        f0, f1, f2 = vff[0], vff[1], vff[2]
        v0 = (c0 if not isf(f0) else f0 + c0) if isf(c0) else f0
        v1 = (c1 if not isf(f1) else f1 + c1) if isf(c1) else f1
        v2 = (c2 if not isf(f2) else f2 + c2) if isf(c2) else f2
        if not isf(c0):
            c0 = 0.0
        if not isf(c1):
            c1 = 0.0
        if isf(v0) and isf(v1):
            v0, v1 = constrain_xy((c0, c1), (v0 - c0, v1 - c1), self.vel_max_xy)
        if isf(v2):
            v2 = min(max(v2, -self.vel_max_up), self.vel_max_down)
        self.vel_sp = [v0, v1, v2]

    def _velocity_control(self, dt_s: float, acc_ff: list[float] | None = None) -> bool:
        """Velocity PID + acceleration feed-forward (the input's, or acc_ff) -> thrust."""
        st = self.states
        isf = is_finite
        vel_sp = self.vel_sp
        s0, s1, s2 = vel_sp
        h0, h1, h2 = isf(s0), isf(s1), isf(s2)
        vel, vacc = st.velocity, st.acceleration
        e0 = s0 - vel[0] if h0 else 0.0
        e1 = s1 - vel[1] if h1 else 0.0
        e2 = s2 - vel[2] if h2 else 0.0
        ax, ay, az = self.input.acceleration if acc_ff is None else acc_ff
        kp, kd, vi = self.vel_p, self.vel_d, self.vel_int
        # velocity PID added NaN-aware to the acceleration feed-forward
        if h0:
            pid = kp[0] * e0 + vi[0] - kd[0] * vacc[0]
            ax = (pid if not isf(ax) else ax + pid) if isf(pid) else ax
        if h1:
            pid = kp[1] * e1 + vi[1] - kd[1] * vacc[1]
            ay = (pid if not isf(ay) else ay + pid) if isf(pid) else ay
        if h2:
            pid = kp[2] * e2 + vi[2] - kd[2] * vacc[2]
            az = (pid if not isf(az) else az + pid) if isf(pid) else az
        return self._acc_to_thrust(dt_s, ax, ay, az, e0, e1, e2, h0, h1, h2)

    def _acc_to_thrust(self, dt_s: float, ax: float, ay: float, az: float, e0: float,
                       e1: float, e2: float, h0: bool, h1: bool, h2: bool) -> bool:
        """Acceleration setpoint -> thrust with the limits, then the anti-windup and the
        velocity integrators (on the axes whose velocity is controlled: h0..h2) from the
        velocity errors e0..e2; False when a result is not finite."""
        self.acc_sp = [ax, ay, az]
        kp, vi = self.vel_p, self.vel_int
        hover = self.hover_thrust
        # acceleration -> thrust, horizontal and vertical decoupled
        n = math.sqrt(ax * ax + ay * ay + GRAVITY_M_S2 * GRAVITY_M_S2)
        bz = limit_tilt((-ax / n, -ay / n, GRAVITY_M_S2 / n), (0.0, 0.0, 1.0),
                        self.tilt_max_rad)
        thrust_ned_z = az * (hover / GRAVITY_M_S2) - hover
        # (min / max written as the builtins compare: max(a, b) = b if b > a else a; the
        # builtins' generic call costs more than the rest of a line here)
        collective = thrust_ned_z / bz[2]
        lim = -self.thr_min
        collective = lim if lim < collective else collective
        tx, ty, tz = bz[0] * collective, bz[1] * collective, bz[2] * collective

        # vertical anti-windup at the thrust limits
        if (tz >= -self.thr_min and e2 >= 0.0) or (tz <= -self.thr_max and e2 <= 0.0):
            e2 = 0.0
        # vertical priority keeping a horizontal margin
        txy = math.hypot(tx, ty)
        thr_max2 = self.thr_max * self.thr_max
        margin = self.thr_xy_margin
        margin = margin if margin < txy else txy
        x = thr_max2 - margin * margin
        lim = -math.sqrt(0.0 if x < 0.0 else x)
        tz = lim if lim > tz else tz
        x = thr_max2 - tz * tz
        txy_max = math.sqrt(0.0 if x < 0.0 else x)
        if txy > txy_max and txy > 0.0:
            tx, ty = tx / txy * txy_max, ty / txy * txy_max
        # horizontal tracking anti-reset windup towards the achievable acceleration
        scale = GRAVITY_M_S2 / hover
        px, py = tx * scale, ty * scale
        if ax * ax + ay * ay > px * px + py * py:
            arw = 2.0 / kp[0] if kp[0] > 0.0 else 0.0
            e0 -= arw * (ax - px)
            e1 -= arw * (ay - py)
        ki = self.vel_i
        if h0:
            vi[0] += ki[0] * e0 * dt_s
        if h1:
            vi[1] += ki[1] * e1 * dt_s
        if h2:
            vi[2] += ki[2] * e2 * dt_s
        x = vi[2]
        x = -GRAVITY_M_S2 if x < -GRAVITY_M_S2 else x
        vi[2] = GRAVITY_M_S2 if x > GRAVITY_M_S2 else x
        self.thr_sp = (tx, ty, tz)
        isfin = math.isfinite
        return (isfin(ax) and isfin(ay) and isfin(az) and isfin(tx) and isfin(ty)
                and isfin(tz))

    # -- outputs --------------------------------------------------------------------------
    def local_position_setpoint(self) -> LocalPositionSetpoint:
        p, v = self.pos_sp, self.vel_sp
        return LocalPositionSetpoint(p[0], p[1], p[2], v[0], v[1], v[2], tuple(self.acc_sp),
                                     self.thr_sp, self.yaw_sp, self.yawspeed_sp)

    def attitude_setpoint(self) -> AttitudeSetpoint:
        q, thrust_body = thrust_to_attitude(self.thr_sp, self.yaw_sp)
        return AttitudeSetpoint(q, thrust_body, self.yawspeed_sp)
