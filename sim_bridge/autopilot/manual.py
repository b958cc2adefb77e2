"""PX4's POSCTL family: Position mode on manual control input (sticks) and Orbit.

Manual control arrives as MAVLink MANUAL_CONTROL (x pitch / forward, y roll / right, r yaw,
each -1000..1000; z throttle 0..1000 with 500 = hold altitude), accepted as PX4's
``mavlink_receiver.cpp`` does when COM_RC_IN_MODE allows MAVLink input (1, 2 or 3). Position
mode (FlightTaskManualPosition): sticks inside MPC_HOLD_DZ hold position; outside it they
command velocity in the heading frame up to MPC_VEL_MANUAL horizontally, MPC_Z_VEL_MAX_UP/DN
vertically, and yaw rate up to MPC_MAN_Y_MAX. Input older than COM_RC_LOSS_T is "Manual
control lost": the vehicle holds (Hold mode). Orbit (MAV_CMD_DO_ORBIT, FlightTaskOrbit):
radius (sign = direction), tangential speed (default 1 m/s), centre and altitude (default:
here). Times: ``now_s`` (the link clock) for input freshness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from contract.modes import FlightMode
from contract.setpoints import PositionSetpoint, Setpoint, VelocitySetpoint
from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome, Severity
from sim_bridge.control import flight_tasks
from sim_bridge.control.cascade_gains import param_value

# PX4 defaults for parameters our vehicle files do not carry
MPC_VEL_MANUAL = 10.0  # m/s
MPC_MAN_Y_MAX = 150.0  # deg/s
MPC_HOLD_DZ = 0.1  # stick fraction
COM_RC_LOSS_T = 0.5  # s
ORBIT_DEFAULT_SPEED = 1.0  # m/s, FlightTaskOrbit's default velocity
ORBIT_RADIUS_MIN, ORBIT_RADIUS_MAX = 1.0, 1000.0  # m, MC_ORBIT_RAD_MAX


@dataclass(frozen=True)
class Sticks:
    """Normalised sticks: forward, right, yaw in -1..1; up in -1..1 (throttle 500 = 0)."""

    forward: float
    right: float
    up: float
    yaw: float


def _dz(v: float) -> float:
    """PX4's stick deadzone, rescaled so the output is continuous (math::deadzone)."""
    if abs(v) <= MPC_HOLD_DZ:
        return 0.0
    return math.copysign((abs(v) - MPC_HOLD_DZ) / (1.0 - MPC_HOLD_DZ), v)


class StickPosition:
    """Position mode from the latest sticks: hold inside the deadzone, velocity outside."""

    disarm_when_done = False

    def __init__(self, host: ManualControl):
        self.host = host
        self.done = False
        self._hold: tuple[float, float, float] | None = None
        self._yaw: float | None = None

    def update(self, ctx: flight_tasks.TaskContext) -> Setpoint:
        """The setpoint for the sticks as they are now."""
        st = self.host.sticks or Sticks(0.0, 0.0, 0.0, 0.0)
        if self._yaw is None:
            self._yaw = ctx.yaw_rad
        fwd, right, up, yaw_in = _dz(st.forward), _dz(st.right), _dz(st.up), _dz(st.yaw)
        if fwd == right == up == yaw_in == 0.0:
            if self._hold is None:
                self._hold = tuple(float(v) for v in ctx.pos_ned_m)
                self._yaw = ctx.yaw_rad
            return PositionSetpoint(self._hold, None, None, self._yaw)
        self._hold = None
        c, s = math.cos(ctx.yaw_rad), math.sin(ctx.yaw_rad)
        vn = MPC_VEL_MANUAL * (fwd * c - right * s)
        ve = MPC_VEL_MANUAL * (fwd * s + right * c)
        v_up = param_value(ctx.params, "MPC_Z_VEL_MAX_UP") if up > 0 else param_value(
            ctx.params, "MPC_Z_VEL_MAX_DN")
        vd = -up * v_up
        if yaw_in != 0.0:
            self._yaw = None
            return VelocitySetpoint((vn, ve, vd), None, math.radians(MPC_MAN_Y_MAX) * yaw_in)
        self._yaw = ctx.yaw_rad if self._yaw is None else self._yaw
        return VelocitySetpoint((vn, ve, vd), self._yaw)


class ManualControl:
    """Manual control input, Position mode and Orbit, mixed into ``Autopilot``.

    Uses from the host: ``core``, ``_mode``, ``_armed``, ``_param``, ``_say``, ``_deny``,
    ``_enter``, ``_start_task``, ``hold``, ``_home_ned``.
    """

    def _init_manual(self) -> None:
        self.sticks: Sticks | None = None
        self._sticks_s: float | None = None
        self._manual_lost = False

    def manual_control(self, now_s: float, x: float, y: float, z: float, r: float) -> bool:
        """One MANUAL_CONTROL (MAVLink units); False when COM_RC_IN_MODE refuses MAVLink."""
        if int(self._param("COM_RC_IN_MODE")) not in (1, 2, 3):
            return False
        clip = lambda v: max(-1.0, min(1.0, v))  # noqa: E731
        self.sticks = Sticks(clip(x / 1000.0), clip(y / 1000.0), clip((z - 500.0) / 500.0),
                             clip(r / 1000.0))
        self._sticks_s = now_s
        if self._manual_lost:
            self._manual_lost = False
            self._say(Severity.INFO, "Manual control regained")
        return True

    def _manual_control_ok(self, now_s: float | None = None) -> bool:
        """Manual control input is present (younger than COM_RC_LOSS_T)."""
        if self._sticks_s is None:
            return False
        return now_s is None or now_s - self._sticks_s <= COM_RC_LOSS_T

    def _enter_stick_mode(self, now_s: float, mode: FlightMode) -> CommandOutcome:
        """Position with manual control input; the other stick modes are not simulated."""
        if mode is not FlightMode.POSCTL:
            return self._deny(f"Mode change to {mode.name} denied: not available")
        if not self._manual_control_ok(now_s):
            return self._deny("Mode change to POSCTL denied: no manual control input")
        self._enter(FlightMode.POSCTL)
        self._start_task(StickPosition(self))
        return ACCEPTED

    def _check_manual_loss(self, now_s: float) -> None:
        if self._mode is not FlightMode.POSCTL or self._manual_lost:
            return
        if not self._manual_control_ok(now_s):
            self._manual_lost = True
            self._say(Severity.CRITICAL, "Manual control lost: holding")
            self.hold(now_s)

    def orbit(self, now_s: float, radius_m: float, speed_m_s: float | None = None,
              center_ne_m: tuple[float, float] | None = None,
              alt_down_m: float | None = None) -> CommandOutcome:
        """Enter Orbit (DO_ORBIT): circle ``center_ne_m`` (default: here) at ``radius_m``."""
        if not self._armed or self.core.landed:
            return self._deny("Orbit denied: vehicle not flying")
        if not math.isfinite(radius_m) or not ORBIT_RADIUS_MIN <= abs(radius_m) <= (
                ORBIT_RADIUS_MAX):
            return self._deny(f"Orbit denied: radius {radius_m:g} m outside "
                              f"{ORBIT_RADIUS_MIN:g}..{ORBIT_RADIUS_MAX:g} m")
        pos = self.core.estimate.pos_ned_m
        if center_ne_m is None:
            center_ne_m = (float(pos[0]), float(pos[1]))
        if alt_down_m is None:
            alt_down_m = float(pos[2])
        speed = ORBIT_DEFAULT_SPEED if speed_m_s is None or not math.isfinite(speed_m_s) or (
            speed_m_s == 0) else abs(speed_m_s)
        speed = min(speed, self._param("MPC_XY_VEL_MAX"))
        self._enter(FlightMode.ORBIT)
        self._start_task(flight_tasks.Orbit(center_ne_m, radius_m, speed, alt_down_m))
        return ACCEPTED
