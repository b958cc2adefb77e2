"""PX4-like autopilot over the simulator core: the mode machine, its tasks and the tick.

Arming (``arming``), the offboard stream (``offboard``), failsafes (``failsafes``) and mission
flight (``mission_flight``, items in ``mission_items``) are mixed into ``Autopilot``; together
they are one autopilot with one state.

One implementation, two transports: ``sim_bridge.mavlink`` drives it from MAVLink
traffic on wall-clock time, and the GCS's in-process adapter drives it in lockstep with the
simulation clock. It does no I/O and reads no clock: every call takes ``now_s``.

Two clocks, stated once:
- ``now_s`` (the argument): the clock link-related timers run on - the offboard setpoint
  stream rate and COM_OF_LOSS_T, the GCS heartbeat timeout COM_DL_LOSS_T. The MAVLink
  endpoint passes wall-clock seconds (so timeouts mean what a pilot expects at any
  ``--speed``); the lockstep adapter passes simulation seconds.
- ``core.t_s``: flight timers - mission hold and loiter times, auto-disarm delays.

Frames: local NED metres relative to the local origin (``origin``, the GPS_GLOBAL_ORIGIN);
home is a point in that frame (set on arming, like PX4). Yaw in radians, 0 = north,
clockwise positive. Parameters are read live from ``params`` at every use, so a PARAM_SET
takes effect immediately.

PX4 behaviour reproduced (PX4 main, 2025): custom modes ``(main << 16) | (sub << 24)``;
arming denied with a reason when pre-arm checks fail; NAV_TAKEOFF climbs to MIS_TAKEOFF_ALT
then Hold; Land disarms COM_DISARM_LAND s after touchdown; no takeoff within COM_DISARM_PRFLT
s of arming disarms; Offboard is entered while the last setpoint is younger than
COM_OF_LOSS_T (``offboardCheck.cpp``: one fresh setpoint is enough) and, for
position/velocity setpoints, with a valid estimate; offboard loss after COM_OF_LOSS_T runs
COM_OBL_RC_ACT; GCS heartbeat loss
after COM_DL_LOSS_T runs NAV_DLL_ACT unless the mode is excepted by COM_DLL_EXCEPT; the
geofence (GF_MAX_HOR_DIST, GF_MAX_VER_DIST around home and the uploaded polygons and circles,
``fence_rally``) runs GF_ACTION; Return flies to home or the closest rally point; battery thresholds
run COM_LOW_BAT_ACT. Disarmed, any mode change is accepted (``UserModeIntention.cpp``) and
arming checks what the mode needs; arming in Takeoff takes off. The stick-driven modes
(Manual, Stabilized, Acro, Altitude, Position) need manual control input, and a failsafe
action that names one of them holds position, as PX4 does with no sticks to fall back on.
A takeoff below the current altitude holds it ("Already higher than takeoff altitude").
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Protocol

import numpy as np

from airframe.param_meta import PARAM_META
from contract.geodetic import GeodeticOrigin, ned_to_geodetic
from contract.modes import FlightMode, LandedState
from contract.setpoints import Setpoint
from contract.state import VehicleState
from sim_bridge.autopilot.arming import Arming
from sim_bridge.autopilot.failsafes import Failsafes
from sim_bridge.autopilot.failure_injection import FailureInjection
from sim_bridge.autopilot.fence_rally import GeofenceRally
from sim_bridge.autopilot.manual import ManualControl
from sim_bridge.autopilot.mission_flight import MissionFlight
from sim_bridge.autopilot.offboard import Offboard
from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome, CommandResult, Severity
from sim_bridge.control import flight_tasks

STICK_MODES = frozenset(
    {
        FlightMode.MANUAL,
        FlightMode.ALTCTL,
        FlightMode.POSCTL,
        FlightMode.ACRO,
        FlightMode.STABILIZED,
    }
)

FLOWN_MODES = STICK_MODES | {
    FlightMode.HOLD, FlightMode.TAKEOFF, FlightMode.LAND, FlightMode.RTL, FlightMode.MISSION,
    FlightMode.OFFBOARD, FlightMode.ORBIT,
}
"""Modes this simulator implements (PX4's others, e.g. Precland, Follow Me, are denied)."""


class SimCoreLike(Protocol):
    """What the autopilot uses of ``sim_bridge.core.SimCore``."""

    t_s: float
    armed: bool
    estimate_valid: bool
    params: Any

    @property
    def estimate(self) -> VehicleState: ...

    @property
    def truth(self) -> VehicleState: ...

    @property
    def landed(self) -> bool: ...

    @property
    def on_ground(self) -> bool: ...

    @property
    def sensors_healthy(self) -> dict[str, bool]: ...

    @property
    def battery(self) -> Any: ...

    def arm(self) -> None: ...

    def disarm(self) -> None: ...

    def set_setpoint(self, sp: Setpoint) -> None: ...

    def set_task(self, task: Any) -> None: ...


class Autopilot(Arming, Offboard, Failsafes, GeofenceRally, MissionFlight, ManualControl,
                FailureInjection):
    """PX4-like flight-mode machine and failsafes driving a ``SimCore``.

    core: the simulator (sim_bridge.core.SimCore or anything with its interface);
    params: the live ParamSet (defaults to ``core.params``); origin: the geodetic origin of the
    local NED frame (what GPS_GLOBAL_ORIGIN reports). Home starts at the vehicle's estimated
    position and moves to where the vehicle is armed.
    """

    def __init__(
        self,
        core: SimCoreLike,
        params: Any = None,
        origin: GeodeticOrigin | None = None,
        *,
        status_capacity: int = 64,
    ):
        if origin is None:
            raise ValueError("Autopilot needs the geodetic origin of the local frame")
        self.core = core
        self.params = params if params is not None else core.params
        self.origin = origin
        self._mode = FlightMode.HOLD
        self._status: deque[tuple[Severity, str]] = deque(maxlen=status_capacity)
        self._home_ned = np.zeros(3)
        self.home_set_count = 0
        self._set_home(core.estimate.pos_ned_m)
        self._init_arming()
        self._init_offboard()
        self._init_failsafes()
        self._init_fence_rally()
        self._init_manual()
        self._task: Any = None
        self._init_mission()
        self._last_tick_sim_s: float | None = None

    # -----------------------------------------------------------------------------------------
    # Read-only state

    @property
    def mode(self) -> FlightMode:
        """Current flight mode."""
        return self._mode

    @property
    def custom_mode(self) -> int:
        """PX4 HEARTBEAT custom_mode of the current mode."""
        return self._mode.custom_mode

    @property
    def landed_state(self) -> LandedState:
        """MAV_LANDED_STATE as PX4's land detector and navigator report it."""
        if self.core.landed:
            return LandedState.ON_GROUND
        if not self._armed:
            return LandedState.IN_AIR  # motors stopped in the air: falling
        if self._mode is FlightMode.TAKEOFF or (
            self._mode is FlightMode.MISSION and self._run.phase == "takeoff"
        ):
            return LandedState.TAKEOFF
        if self._mode is FlightMode.LAND or (
            self._mode is FlightMode.MISSION and self._run.phase == "land"
        ):
            return LandedState.LANDING
        if (
            self._mode is FlightMode.RTL
            and isinstance(self._task, flight_tasks.ReturnToLaunch)
            and self._task.stage == "land"
        ):
            return LandedState.LANDING
        return LandedState.IN_AIR

    @property
    def home_ned_m(self) -> np.ndarray:
        """Home position in local NED [m] (a copy)."""
        return self._home_ned.copy()

    @property
    def home_geodetic(self) -> tuple[float, float, float]:
        """Home as (lat deg, lon deg, alt m AMSL)."""
        return ned_to_geodetic(self.origin, *self._home_ned)

    # -- status texts

    def drain_status_texts(self) -> list[tuple[Severity, str]]:
        """Return and forget the queued (severity, text) messages, oldest first."""
        out = list(self._status)
        self._status.clear()
        return out

    @property
    def status_texts(self) -> deque[tuple[Severity, str]]:
        """The pending (severity, text) queue (the endpoint drains it into STATUSTEXT)."""
        return self._status

    def _say(self, severity: Severity, text: str) -> None:
        self._status.append((severity, text))

    # -----------------------------------------------------------------------------------------
    # Commands

    def takeoff(self, now_s: float, alt_m: float | None = None) -> CommandOutcome:
        """Switch to AUTO_TAKEOFF and climb to ``alt_m`` above home (MIS_TAKEOFF_ALT if None).

        PX4 navigator ``takeoff.cpp``: no altitude -> "Using default takeoff altitude"
        (MIS_TAKEOFF_ALT); an altitude below the current one is raised to it ("Already higher
        than takeoff altitude", the vehicle does not go down) instead of being refused.
        """
        if not self._armed:
            return self._deny("Takeoff denied: vehicle not armed")
        if not self.core.estimate_valid:
            return self._deny("Takeoff denied: no valid position estimate")
        target = alt_m
        if target is None or not math.isfinite(target):
            target = self._param("MIS_TAKEOFF_ALT")
            self._say(Severity.INFO, f"Using default takeoff altitude: {target:.1f} m")
        here = float(self._home_ned[2] - self.core.estimate.pos_ned_m[2])
        if target < here:
            target = here
            self._say(Severity.CRITICAL, "Already higher than takeoff altitude")
        self._enter(FlightMode.TAKEOFF)
        self._start_task(flight_tasks.Takeoff(alt_m=target))
        self._say(Severity.INFO, f"Takeoff to {target:.1f} m above home")
        return ACCEPTED

    def land(self, now_s: float) -> CommandOutcome:
        """Switch to AUTO_LAND: descend where the vehicle is and disarm on touchdown."""
        if not self._armed:
            return self._deny("Land denied: vehicle not armed")
        self._enter(FlightMode.LAND)
        self._start_task(flight_tasks.Land())
        self._say(Severity.INFO, "Landing at current position")
        return ACCEPTED

    def hold(self, now_s: float, position_ned_m: tuple[float, float, float] | None = None,
             yaw_rad: float | None = None) -> CommandOutcome:
        """Switch to AUTO_LOITER (Hold) at the current position or at ``position_ned_m``."""
        self._enter(FlightMode.HOLD)
        if self._armed and not self.core.landed:
            self._hold_task(position_ned_m, yaw_rad)
        elif self._armed:
            self._clear_control()
        return ACCEPTED

    def goto(self, now_s: float, position_ned_m: tuple[float, float, float],
             yaw_rad: float | None = None, speed_m_s: float | None = None) -> CommandOutcome:
        """Fly to a point and hold there (PX4's DO_REPOSITION: Hold at a new position).

        Horizontal speed ``speed_m_s`` if given and > 0, else MPC_XY_CRUISE (FlightTaskAuto's
        cruise speed), never above MPC_XY_VEL_MAX.
        """
        if not self._armed or self.core.landed:
            return self._deny("Reposition denied: vehicle not flying")
        if not all(math.isfinite(v) for v in position_ned_m):
            return self._deny("Reposition denied: position not finite")
        cruise = self._param("MPC_XY_CRUISE")
        if speed_m_s is not None and math.isfinite(speed_m_s) and speed_m_s > 0:
            cruise = speed_m_s
        cruise = min(cruise, self._param("MPC_XY_VEL_MAX"))
        self._enter(FlightMode.HOLD)
        target = tuple(float(v) for v in position_ned_m)
        if not self._reposition_allowed(target):
            # PX4 navigator: the commander accepts and switches to Hold, the navigator ignores
            # the reposition ("Reposition is outside geofence", geofence_allows_position)
            self._say(Severity.CRITICAL, "Reposition is outside geofence")
            if not isinstance(self._task, flight_tasks.Hold | flight_tasks.Goto):
                self._hold_task(None, None)
            return ACCEPTED
        self._start_task(flight_tasks.Goto(target, cruise_m_s=cruise, yaw_rad=yaw_rad))
        return ACCEPTED

    def rtl(self, now_s: float) -> CommandOutcome:
        """Switch to AUTO_RTL: climb to RTL_RETURN_ALT above the destination (home or the rally
        point PX4 chooses, ``rtl_destination``), fly there, descend, land, disarm."""
        if not self._armed:
            return self._deny("Return denied: vehicle not armed")
        if not self.core.estimate_valid:
            return self._deny("Return denied: no valid position estimate")
        dest = self._rtl_destination()
        self._enter(FlightMode.RTL)
        self._start_task(self._rtl_task(dest.ned))
        if dest.kind == "home":
            self._say(Severity.INFO, "Returning to launch")
        self._announce_return(dest)  # PX4's only text for any destination
        self._rtl_land_said = False
        return ACCEPTED

    def set_mode(self, now_s: float, main_mode: int, sub_mode: int = 0) -> CommandOutcome:
        """Mode change by PX4 (main, sub) numbers, as DO_SET_MODE requests it.

        Disarmed, any mode is accepted (PX4 ``UserModeIntention.cpp``: "Always allow mode
        change while disarmed"); what it needs is checked when arming. Armed, the mode must be
        able to run now.
        """
        mode = FlightMode.from_px4(main_mode, sub_mode)
        if mode is None or mode is FlightMode.UNKNOWN:
            return self._deny(f"Mode change denied: unknown mode {main_mode}/{sub_mode}")
        if mode not in FLOWN_MODES:
            return self._deny(f"Mode change to {mode.name} denied: not available")
        if not self._armed:
            if mode is FlightMode.MISSION and self._mission:
                return self.start_mission(now_s)
            self._enter(mode)
            return ACCEPTED
        if mode is self._mode and mode is not FlightMode.OFFBOARD:
            return ACCEPTED
        if mode in STICK_MODES:
            return self._enter_stick_mode(now_s, mode)
        if mode is FlightMode.HOLD:
            return self.hold(now_s)
        if mode is FlightMode.TAKEOFF:
            return self.takeoff(now_s)
        if mode is FlightMode.LAND:
            return self.land(now_s)
        if mode is FlightMode.RTL:
            return self.rtl(now_s)
        if mode is FlightMode.MISSION:
            return self.start_mission(now_s)
        if mode is FlightMode.OFFBOARD:
            return self._enter_offboard(now_s)
        if mode is FlightMode.ORBIT:
            return self._deny("Mode change to ORBIT denied: use MAV_CMD_DO_ORBIT")
        return self._deny(f"Mode change to {mode.name} denied: not available")

    def set_base_mode(self, now_s: float, base_mode: int) -> CommandOutcome:
        """DO_SET_MODE without CUSTOM_MODE_ENABLED: PX4's commander maps the plain flags.

        AUTO -> Mission; MANUAL_INPUT with GUIDED -> Position, with STABILIZE -> Stabilized,
        alone -> Manual; no mode flag: nothing changes (accepted), as PX4 does.
        """
        auto, manual, guided, stabilize = 4, 64, 8, 16  # MAV_MODE_FLAG bits
        if base_mode & auto:
            return self.set_mode(now_s, *FlightMode.MISSION.value)
        if base_mode & manual:
            if base_mode & guided:
                return self.set_mode(now_s, *FlightMode.POSCTL.value)
            if base_mode & stabilize:
                return self.set_mode(now_s, *FlightMode.STABILIZED.value)
            return self.set_mode(now_s, *FlightMode.MANUAL.value)
        return ACCEPTED

    def set_home(self, now_s: float, position_ned_m: tuple[float, float, float] | None = None
                 ) -> CommandOutcome:
        """Set home to the current position (None) or a given local NED point."""
        pos = self.core.estimate.pos_ned_m if position_ned_m is None else position_ned_m
        if not all(math.isfinite(v) for v in pos):
            return self._deny("Set home denied: position not finite")
        self._set_home(pos)
        return ACCEPTED

    def _set_home(self, pos_ned_m) -> None:
        """Home for the autopilot and for the core's tasks (Takeoff/Land/RTL heights)."""
        self._home_ned = np.array(pos_ned_m, dtype=float)
        self.core.home_ned_m = self._home_ned.copy()
        self.home_set_count += 1

    # -----------------------------------------------------------------------------------------
    # Periodic update

    def tick(self, now_s: float) -> None:
        """Advance timers, task transitions and failsafes; call after every few physics steps."""
        core = self.core
        t = core.t_s
        dt = 0.0 if self._last_tick_sim_s is None else max(0.0, t - self._last_tick_sim_s)
        self._last_tick_sim_s = t
        if self._armed and not core.armed:
            # the core disarms by itself after a landing task or COM_DISARM_LAND, or on a crash
            self._armed = False
            if core.landed:
                self._say(Severity.INFO, "Disarmed after landing")
            else:
                self._say(Severity.CRITICAL, "Motors stopped by the vehicle (crash)")
            self._after_disarm()
        landed = bool(core.landed)
        if self._armed:
            self._update_landing(t, landed)
        if not self._armed:
            self._check_gcs_link(now_s)
            self._check_geofence(armed=False)
            return
        self._update_task()
        self._check_manual_loss(now_s)
        if self._mode is FlightMode.MISSION:
            self._mission_step(t, dt)
        self._check_failsafes(now_s)

    # -- tasks

    def _start_task(self, task: Any) -> None:
        self._task = task
        self.core.set_task(task)

    def _clear_control(self) -> None:
        """No task and no held setpoint: the core holds position (or idles on the ground)."""
        self._start_task(None)
        self.core.set_setpoint(None)

    def _hold_task(self, position_ned_m, yaw_rad) -> None:
        pos = None if position_ned_m is None else tuple(float(v) for v in position_ned_m)
        self._start_task(self._make_hold(pos, yaw_rad))

    @staticmethod
    def _make_hold(pos, yaw_rad):
        if yaw_rad is None:
            return flight_tasks.Hold(pos)
        return flight_tasks.Hold(pos, yaw_rad=yaw_rad)

    def _rtl_task(self, destination_ned_m=None):
        dest = self._home_ned if destination_ned_m is None else destination_ned_m
        return flight_tasks.ReturnToLaunch(
            home_ned_m=tuple(float(v) for v in dest),
            return_alt_m=self._param("RTL_RETURN_ALT"),
            descend_alt_m=self._param("RTL_DESCEND_ALT"),
            land_delay_s=self._param("RTL_LAND_DELAY"),
            cruise_m_s=self._cruise_speed(),
        )

    def _update_task(self) -> None:
        task = self._task
        if (self._mode is FlightMode.RTL and isinstance(task, flight_tasks.ReturnToLaunch)
                and task.stage == "land" and not self._rtl_land_said):
            self._rtl_land_said = True
            self._say(Severity.INFO, "RTL: land at destination")  # PX4 rtl_direct.cpp
        if task is None or not getattr(task, "done", False):
            return
        if self._mode is FlightMode.TAKEOFF and isinstance(task, flight_tasks.Takeoff):
            self._say(Severity.INFO, "Takeoff complete: holding")
            self._enter(FlightMode.HOLD)
            self._hold_task(self._takeoff_hold_point(task), None)

    def _takeoff_hold_point(self, task: Any) -> tuple[float, float, float]:
        """Where a finished takeoff holds: above the current spot at the takeoff altitude."""
        pos = self.core.estimate.pos_ned_m
        alt = task.alt_m if task.alt_m is not None else self._param("MIS_TAKEOFF_ALT")
        return float(pos[0]), float(pos[1]), float(self._home_ned[2] - alt)

    def _enter(self, mode: FlightMode) -> None:
        if mode is not self._mode:
            if self._mode is FlightMode.MISSION and self._run.leg is not None:
                self._run.phase = "idle"
                self._run.leg = None
            self._mode = mode
        self._failsafe_reason = None

    def _deny(self, reason: str) -> CommandOutcome:
        self._say(Severity.CRITICAL, reason)
        return CommandOutcome(CommandResult.DENIED, reason)

    def _param(self, name: str) -> float:
        """Live value of a PX4 parameter; PX4's default when the vehicle's set lacks it."""
        if name in self.params:
            return float(self.params.get(name))
        meta = PARAM_META.get(name)
        if meta is not None:
            return float(meta.default)
        raise KeyError(f"autopilot needs parameter {name!r}, absent from the vehicle's parameters")

