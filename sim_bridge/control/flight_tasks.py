"""Auto behaviours (PX4 flight tasks): takeoff, hold, goto, orbit, land, return to launch.

A task turns the vehicle's estimate into a setpoint at the outer-loop rate: `update(ctx)`
returns a Setpoint; `done` tells whether it finished (a finished task keeps producing a
sensible setpoint: Takeoff holds the reached altitude, Land idles on the ground).
`disarm_when_done` asks SimCore to disarm once done; no task sets it: PX4's navigator does not
disarm after a landing, the commander's land detector does, COM_DISARM_LAND s after "Landing
detected" (``sim_bridge.autopilot.arming``).
Speeds, altitudes and acceptance radii come from PX4 parameters (MPC_TKO_SPEED, MPC_LAND_SPEED,
MPC_LAND_ALT1/2, MPC_Z_V_AUTO_DN/UP, MPC_XY_CRUISE, RTL_*, NAV_MC_ALT_RAD, NAV_ACC_RAD,
MIS_TAKEOFF_ALT) unless given explicitly. Frames: local NED [m], altitudes above home [m].
Pure: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from airframe.params import ParamSet
from contract.setpoints import PositionSetpoint, Setpoint, Vec3
from sim_bridge.control.cascade_gains import param_value


@dataclass(frozen=True, slots=True)
class TaskContext:
    """What a task sees each update: time [s], estimate (NED), heading, landed, parameters."""

    t_s: float
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    yaw_rad: float
    landed: bool
    params: ParamSet
    home_ned_m: Vec3 = (0.0, 0.0, 0.0)


class FlightTask(Protocol):
    """A setpoint generator with a completion flag."""

    done: bool
    disarm_when_done: bool

    def update(self, ctx: TaskContext) -> Setpoint:
        """The setpoint for this instant."""
        ...


def _speed_toward(current: float, target: float, speed: float, dt: float) -> float:
    step = speed * dt
    if abs(target - current) <= step:
        return target
    return current + math.copysign(step, target - current)


class Takeoff:
    """Climb vertically to alt_m above home (default MIS_TAKEOFF_ALT).

    The climb follows a trapezoidal speed profile: accelerate at MPC_ACC_UP_MAX to
    MPC_TKO_SPEED, brake at MPC_ACC_DOWN_MAX into the target, sent as position + velocity +
    acceleration feed-forward (PX4 smooths its takeoff the same way). Done when the profile
    has arrived and the altitude is within NAV_MC_ALT_RAD; then holds there.
    """

    disarm_when_done = False

    def __init__(self, alt_m: float | None = None, speed_m_s: float | None = None):
        self.alt_m = alt_m
        self.speed_m_s = speed_m_s
        self.done = False
        self._start: Vec3 | None = None
        self._yaw = 0.0
        self._z_sp = 0.0
        self._v_sp = 0.0
        self._t_last: float | None = None

    def update(self, ctx: TaskContext) -> Setpoint:
        """Position setpoint along the climb profile, with velocity/acceleration feed-forward."""
        p = ctx.params
        alt = self.alt_m if self.alt_m is not None else param_value(p, "MIS_TAKEOFF_ALT")
        speed = self.speed_m_s if self.speed_m_s is not None else param_value(p, "MPC_TKO_SPEED")
        z_target = ctx.home_ned_m[2] - alt
        if self._start is None:
            self._start = ctx.pos_ned_m
            self._yaw = ctx.yaw_rad
            self._z_sp = ctx.pos_ned_m[2]
            self._t_last = ctx.t_s
        dt = ctx.t_s - (self._t_last if self._t_last is not None else ctx.t_s)
        self._t_last = ctx.t_s
        acc_up = param_value(p, "MPC_ACC_UP_MAX")
        brake = param_value(p, "MPC_ACC_DOWN_MAX")
        dist = z_target - self._z_sp  # < 0 while climbing
        direction = -1.0 if dist < 0.0 else 1.0
        acc = 0.0
        if dt > 0.0:
            v_goal = min(speed, math.sqrt(2.0 * brake * abs(dist)))
            dv = min(max(v_goal - self._v_sp, -brake * dt), acc_up * dt)
            self._v_sp += dv
            acc = dv / dt
            step = self._v_sp * dt
            if step >= abs(dist) or abs(dist) < 1e-4:
                self._z_sp, self._v_sp, acc = z_target, 0.0, 0.0
            else:
                self._z_sp += direction * step
        arrived = self._z_sp == z_target
        if arrived and abs(ctx.pos_ned_m[2] - z_target) <= param_value(p, "NAV_MC_ALT_RAD"):
            self.done = True
        n0, e0, _ = self._start
        return PositionSetpoint((n0, e0, self._z_sp), (0.0, 0.0, direction * self._v_sp),
                                (0.0, 0.0, direction * acc), self._yaw)


class Hold:
    """Hold a position (default: the estimate when the task starts) and heading.

    Never done by itself: it holds until replaced.
    """

    disarm_when_done = False

    def __init__(self, position_ned_m: Vec3 | None = None, yaw_rad: float | None = None):
        self.position_ned_m = position_ned_m
        self.yaw_rad = yaw_rad
        self.done = False

    def update(self, ctx: TaskContext) -> Setpoint:
        """Position setpoint at the hold point."""
        if self.position_ned_m is None:
            self.position_ned_m = ctx.pos_ned_m
        if self.yaw_rad is None:
            self.yaw_rad = ctx.yaw_rad
        return PositionSetpoint(self.position_ned_m, None, None, self.yaw_rad)


class Goto:
    """Fly to a point at a cruise speed and hold there (PX4 DO_REPOSITION / FlightTaskAuto).

    Far from the target the horizontal setpoint tracks the estimate with a velocity
    feed-forward of ``cruise_m_s`` toward the target (MPC_XY_CRUISE when None), as RTL's return
    leg does; within ``cruise_m_s / MPC_XY_P`` of it, plain position control onto the target.
    Never done by itself: it holds until replaced.
    """

    disarm_when_done = False

    def __init__(self, position_ned_m: Vec3, cruise_m_s: float | None = None,
                 yaw_rad: float | None = None):
        self.position_ned_m = position_ned_m
        self.cruise_m_s = cruise_m_s
        self.yaw_rad = yaw_rad
        self.done = False

    def update(self, ctx: TaskContext) -> Setpoint:
        """Cruise toward the target, then hold it."""
        if self.yaw_rad is None:
            self.yaw_rad = ctx.yaw_rad
        n, e, d = self.position_ned_m
        cruise = (self.cruise_m_s if self.cruise_m_s is not None
                  else param_value(ctx.params, "MPC_XY_CRUISE"))
        dn, de = n - ctx.pos_ned_m[0], e - ctx.pos_ned_m[1]
        dist = math.hypot(dn, de)
        if dist * param_value(ctx.params, "MPC_XY_P") <= cruise:
            return PositionSetpoint(self.position_ned_m, None, None, self.yaw_rad)
        ff = (dn / dist * cruise, de / dist * cruise, 0.0)
        return PositionSetpoint((ctx.pos_ned_m[0], ctx.pos_ned_m[1], d), ff, None, self.yaw_rad)


class Orbit:
    """Circle a centre at a tangential speed, facing it (PX4 FlightTaskOrbit, DO_ORBIT).

    radius_m > 0 flies clockwise seen from above, < 0 counter-clockwise (MAV_CMD_DO_ORBIT);
    speed_m_s is the tangential speed (clamped so the centripetal acceleration stays below
    ``max_acc_m_s2``); alt_down_m the NED down coordinate flown. Horizontally the task
    commands the tangential velocity plus MPC_XY_P times the radius error toward the circle,
    with the centripetal acceleration as feed-forward; altitude is position-held. Never done.
    """

    disarm_when_done = False

    def __init__(self, center_ne_m: tuple[float, float], radius_m: float, speed_m_s: float,
                 alt_down_m: float, max_acc_m_s2: float = 2.0):
        self.center_ne_m = center_ne_m
        self.radius_m = abs(radius_m)
        self.direction = 1.0 if radius_m >= 0 else -1.0
        v_max = math.sqrt(max_acc_m_s2 * self.radius_m)
        self.speed_m_s = min(abs(speed_m_s), v_max)
        self.alt_down_m = alt_down_m
        self.done = False

    def update(self, ctx: TaskContext) -> Setpoint:
        """Setpoint on the circle, tangential velocity and centripetal acceleration."""
        cn, ce = self.center_ne_m
        dn, de = ctx.pos_ned_m[0] - cn, ctx.pos_ned_m[1] - ce
        bearing = math.atan2(de, dn) if math.hypot(dn, de) > 1e-3 else 0.0
        r, v, s = self.radius_m, self.speed_m_s, self.direction
        # clockwise from above = bearing increasing (north -> east)
        tangent = (-math.sin(bearing) * s, math.cos(bearing) * s)
        # velocity-driven like FlightTaskOrbit: tangential speed plus a radial correction
        # (MPC_XY_P on the radius error); xy position tracks the estimate, z is held
        k = param_value(ctx.params, "MPC_XY_P")
        radial = k * (r - math.hypot(dn, de))
        pos = (ctx.pos_ned_m[0], ctx.pos_ned_m[1], self.alt_down_m)
        vel = (tangent[0] * v + math.cos(bearing) * radial,
               tangent[1] * v + math.sin(bearing) * radial, 0.0)
        acc_c = v * v / r if r > 0 else 0.0
        acc = (-math.cos(bearing) * acc_c, -math.sin(bearing) * acc_c, 0.0)
        yaw = math.atan2(-de, -dn)  # face the centre
        return PositionSetpoint(pos, vel, acc, yaw)


class Land:
    """Descend over a point (default: where the task starts) and finish when landed.

    Descent speed: MPC_Z_V_AUTO_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below MPC_LAND_ALT2,
    linear in between (PX4's landing speed schedule). Done when the land detector reports
    landed; then SimCore disarms.
    """

    disarm_when_done = False

    def __init__(self, position_ne_m: tuple[float, float] | None = None,
                 speed_m_s: float | None = None, yaw_rad: float | None = None):
        self.position_ne_m = position_ne_m
        self.speed_m_s = speed_m_s
        self.yaw_rad = yaw_rad
        self.done = False

    def descent_speed(self, ctx: TaskContext) -> float:
        """Descent speed [m/s] at the current height above home."""
        if self.speed_m_s is not None:
            return self.speed_m_s
        p = ctx.params
        land = param_value(p, "MPC_LAND_SPEED")
        fast = max(param_value(p, "MPC_Z_V_AUTO_DN"), land)
        alt1 = param_value(p, "MPC_LAND_ALT1")
        alt2 = param_value(p, "MPC_LAND_ALT2")
        h = ctx.home_ned_m[2] - ctx.pos_ned_m[2]
        if h >= alt1:
            return fast
        if h <= alt2 or alt1 <= alt2:
            return land
        return land + (fast - land) * (h - alt2) / (alt1 - alt2)

    def update(self, ctx: TaskContext) -> Setpoint:
        """xy position hold with a downward velocity (z position tracks the estimate)."""
        if self.position_ne_m is None:
            self.position_ne_m = (ctx.pos_ned_m[0], ctx.pos_ned_m[1])
        if self.yaw_rad is None:
            self.yaw_rad = ctx.yaw_rad
        if ctx.landed:
            self.done = True
        n, e = self.position_ne_m
        return PositionSetpoint(
            (n, e, ctx.pos_ned_m[2]), (0.0, 0.0, self.descent_speed(ctx)), None, self.yaw_rad
        )


class ReturnToLaunch:
    """PX4-like RTL: climb to the return altitude, fly home, descend, wait, land.

    Stages: 'climb' to max(current, return_alt_m) above home at MPC_Z_V_AUTO_UP; 'return' to
    home at return altitude, horizontal speed cruise_m_s (MPC_XY_CRUISE); the descent begins
    within NAV_ACC_RAD of home, down to descend_alt_m (RTL_DESCEND_ALT) at MPC_Z_V_AUTO_DN;
    'loiter' for land_delay_s (RTL_LAND_DELAY; < 0 = forever); 'land' over home.
    """

    disarm_when_done = False

    def __init__(
        self,
        home_ned_m: Vec3 = (0.0, 0.0, 0.0),
        return_alt_m: float | None = None,
        descend_alt_m: float | None = None,
        land_delay_s: float | None = None,
        cruise_m_s: float | None = None,
    ):
        self.home_ned_m = home_ned_m
        self.return_alt_m = return_alt_m
        self.descend_alt_m = descend_alt_m
        self.land_delay_s = land_delay_s
        self.cruise_m_s = cruise_m_s
        self.stage = "climb"
        self.done = False
        self._yaw: float | None = None
        self._z_sp: float | None = None
        self._t_last: float | None = None
        self._loiter_t0: float | None = None
        self._land = Land(position_ne_m=(home_ned_m[0], home_ned_m[1]))

    def _p(self, value: float | None, ctx: TaskContext, name: str) -> float:
        return value if value is not None else param_value(ctx.params, name)

    def update(self, ctx: TaskContext) -> Setpoint:
        """The setpoint of the current stage."""
        if self._yaw is None:
            self._yaw = ctx.yaw_rad
            self._z_sp = ctx.pos_ned_m[2]
            self._t_last = ctx.t_s
            self._start_ne = (ctx.pos_ned_m[0], ctx.pos_ned_m[1])
            self._z_start = ctx.pos_ned_m[2]
            if ctx.landed:
                self.stage = "land"
        dt = ctx.t_s - (self._t_last if self._t_last is not None else ctx.t_s)
        self._t_last = ctx.t_s
        hn, he, hd = self.home_ned_m
        ret_alt = self._p(self.return_alt_m, ctx, "RTL_RETURN_ALT")
        desc_alt = min(self._p(self.descend_alt_m, ctx, "RTL_DESCEND_ALT"), ret_alt)
        cruise = self._p(self.cruise_m_s, ctx, "MPC_XY_CRUISE")
        alt_rad = param_value(ctx.params, "NAV_MC_ALT_RAD")
        z_ret = min(hd - ret_alt, self._z_start)
        assert self._z_sp is not None
        if self.stage == "climb":
            up = param_value(ctx.params, "MPC_Z_V_AUTO_UP")
            self._z_sp = _speed_toward(self._z_sp, z_ret, up, dt)
            if self._z_sp == z_ret and abs(ctx.pos_ned_m[2] - z_ret) <= alt_rad:
                self.stage = "return"
            n0, e0 = self._start_ne
            return PositionSetpoint((n0, e0, self._z_sp), None, None, self._yaw)
        if self.stage == "return":
            dn, de = hn - ctx.pos_ned_m[0], he - ctx.pos_ned_m[1]
            dist = math.hypot(dn, de)
            if dist <= param_value(ctx.params, "NAV_ACC_RAD"):
                self.stage = "descend"
            if dist * param_value(ctx.params, "MPC_XY_P") <= cruise:
                # close in: position control onto home (speed falls off with the distance)
                return PositionSetpoint((hn, he, self._z_sp), None, None, self._yaw)
            # far: cruise toward home (xy position tracks the estimate, velocity feed-forward)
            ff = (dn / dist * cruise, de / dist * cruise, 0.0)
            sp = (ctx.pos_ned_m[0], ctx.pos_ned_m[1], self._z_sp)
            return PositionSetpoint(sp, ff, None, self._yaw)
        if self.stage == "descend":
            down = param_value(ctx.params, "MPC_Z_V_AUTO_DN")
            z_desc = hd - desc_alt
            self._z_sp = _speed_toward(self._z_sp, max(z_desc, self._z_sp), down, dt)
            if self._z_sp >= z_desc and abs(ctx.pos_ned_m[2] - z_desc) <= alt_rad:
                self.stage = "loiter"
                self._loiter_t0 = ctx.t_s
            return PositionSetpoint((hn, he, self._z_sp), None, None, self._yaw)
        if self.stage == "loiter":
            delay = self._p(self.land_delay_s, ctx, "RTL_LAND_DELAY")
            assert self._loiter_t0 is not None
            if delay >= 0.0 and ctx.t_s - self._loiter_t0 >= delay:
                self.stage = "land"
            return PositionSetpoint((hn, he, self._z_sp), None, None, self._yaw)
        sp = self._land.update(ctx)
        self.done = self._land.done
        return sp
