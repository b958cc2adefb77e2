"""PX4-like autopilot logic over the simulator core: modes, arming, failsafes, missions.

One implementation, two transports: ``sim_bridge.mavlink_endpoint`` drives it from MAVLink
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
s of arming disarms; Offboard is entered only after setpoints arrived at >= 2 Hz for more
than one second (PX4 user guide, Offboard mode) and, for position/velocity setpoints, with a
valid estimate; offboard loss after COM_OF_LOSS_T runs COM_OBL_RC_ACT; GCS heartbeat loss
after COM_DL_LOSS_T runs NAV_DLL_ACT unless the mode is excepted by COM_DLL_EXCEPT; the
geofence (GF_MAX_HOR_DIST, GF_MAX_VER_DIST around home) runs GF_ACTION; battery thresholds
run COM_LOW_BAT_ACT. There is no RC in the simulator, so the stick-driven modes (Manual,
Stabilized, Acro, Altitude, Position) are refused, and a failsafe action that names one of
them holds position, as PX4 does when it has no sticks to fall back on.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, Protocol

import numpy as np

from airframe.param_meta import PARAM_META
from contract.modes import FlightMode, LandedState
from sim_bridge import flight_tasks
from sim_bridge.geodetic import GeodeticOrigin, geodetic_to_ned, ned_to_geodetic
from sim_bridge.setpoints import (
    PositionSetpoint,
    Setpoint,
    VelocitySetpoint,
)
from sim_bridge.state import VehicleState

# PX4 offboard entry rule: a stream of >= 2 Hz for more than one second.
OFFBOARD_MIN_RATE_HZ = 2.0
OFFBOARD_MIN_STREAM_S = 1.0



class CommandResult(IntEnum):
    """Outcome of a command, with MAVLink MAV_RESULT codes."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


@dataclass(frozen=True, slots=True)
class CommandOutcome:
    """What a command did: a MAV_RESULT-like code and, unless accepted, why."""

    result: CommandResult
    reason: str = ""

    @property
    def accepted(self) -> bool:
        """True when the command was accepted."""
        return self.result is CommandResult.ACCEPTED


ACCEPTED = CommandOutcome(CommandResult.ACCEPTED)


class Severity(IntEnum):
    """STATUSTEXT severities (MAVLink MAV_SEVERITY)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


STICK_MODES = frozenset(
    {
        FlightMode.MANUAL,
        FlightMode.ALTCTL,
        FlightMode.POSCTL,
        FlightMode.ACRO,
        FlightMode.STABILIZED,
    }
)

# MAV_CMD numbers of mission items the autopilot flies or steps over.
NAV_WAYPOINT = 16
NAV_LOITER_UNLIM = 17
NAV_LOITER_TURNS = 18
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
NAV_DELAY = 93
DO_CHANGE_SPEED = 178
NAV_COMMANDS = frozenset(
    {NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF,
     NAV_DELAY}
)
# DO/condition items PX4 multicopter missions accept; they take no flight time here.
SKIPPED_COMMANDS = frozenset({DO_CHANGE_SPEED, 177, 112, 113, 114, 115, 183, 184, 189, 195, 197,
                              200, 201, 203, 205, 206, 214, 530, 531, 1000, 1001, 2000, 2001,
                              2003, 2004, 2500, 2501})

# MAV_FRAME values accepted in missions: global frames only, like PX4.
FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11
_AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
_RELATIVE_FRAMES = frozenset(
    {
        FRAME_GLOBAL_RELATIVE_ALT,
        FRAME_GLOBAL_RELATIVE_ALT_INT,
        FRAME_GLOBAL_TERRAIN_ALT,
        FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)


class MissionResult(IntEnum):
    """Mission upload verdicts (MAVLink MAV_MISSION_RESULT)."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


class MissionState(IntEnum):
    """MAVLink MISSION_STATE (MISSION_CURRENT.mission_state)."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item with MAVLink MISSION_ITEM_INT meaning (lat/lon in degrees).

    frame: MAV_FRAME; command: MAV_CMD; param1..4 as the command defines them; alt_m in the
    frame's altitude reference (AMSL for GLOBAL, above home for the RELATIVE frames).
    """

    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    autocontinue: bool = True


class MissionError(ValueError):
    """A mission is not flyable; ``result`` is the MAV_MISSION_RESULT, ``seq`` the item."""

    def __init__(self, result: MissionResult, seq: int, message: str):
        super().__init__(f"mission item {seq}: {message}")
        self.result = result
        self.seq = seq


def validate_mission(items: list[MissionItem]) -> None:
    """Raise MissionError for the first item PX4's multicopter mission check would refuse."""
    for i, item in enumerate(items):
        if item.seq != i:
            raise MissionError(MissionResult.INVALID_SEQUENCE, i, f"seq {item.seq} at index {i}")
        if item.command == NAV_LOITER_TURNS:
            raise MissionError(
                MissionResult.UNSUPPORTED,
                i,
                "NAV_LOITER_TURNS (18) is not flown by PX4 multicopters; export circles as "
                "waypoints or fly them in offboard",
            )
        if item.command in NAV_COMMANDS:
            if item.command == NAV_RETURN_TO_LAUNCH:
                continue
            if item.command == NAV_DELAY:
                if not (math.isfinite(item.param1) and item.param1 >= -1):
                    raise MissionError(MissionResult.INVALID_PARAM1, i, "delay must be >= 0 s")
                continue
            if item.frame not in _AMSL_FRAMES | _RELATIVE_FRAMES:
                raise MissionError(
                    MissionResult.UNSUPPORTED_FRAME,
                    i,
                    f"frame {item.frame} unsupported (PX4 missions use global frames 0, 3, 5, 6)",
                )
            if not (math.isfinite(item.alt_m)):
                raise MissionError(MissionResult.INVALID_PARAM7, i, "altitude is not finite")
            needs_position = item.command != NAV_TAKEOFF
            has_position = _has_latlon(item)
            if needs_position and item.command != NAV_LAND and not has_position:
                raise MissionError(
                    MissionResult.INVALID_PARAM5_X, i, "latitude/longitude missing or invalid"
                )
            if has_position and not (-90 <= item.lat_deg <= 90):
                raise MissionError(MissionResult.INVALID_PARAM5_X, i, "latitude out of range")
            if has_position and not (-180 <= item.lon_deg <= 180):
                raise MissionError(MissionResult.INVALID_PARAM6_Y, i, "longitude out of range")
            if item.command == NAV_LOITER_TIME and not (
                math.isfinite(item.param1) and item.param1 >= 0
            ):
                raise MissionError(MissionResult.INVALID_PARAM1, i, "loiter time must be >= 0 s")
        elif item.command not in SKIPPED_COMMANDS:
            raise MissionError(
                MissionResult.UNSUPPORTED, i, f"command {item.command} is not supported"
            )


def _has_latlon(item: MissionItem) -> bool:
    return (
        math.isfinite(item.lat_deg)
        and math.isfinite(item.lon_deg)
        and not (item.lat_deg == 0.0 and item.lon_deg == 0.0)
    )


class SimCoreLike(Protocol):
    """What the autopilot uses of ``sim_bridge.core.SimCore``."""

    t_s: float
    armed: bool
    estimate_valid: bool
    params: Any

    @property
    def estimate(self) -> VehicleState: ...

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


# ---------------------------------------------------------------------------------------------
# Small pure helpers


def yaw_from_q(q_wxyz: np.ndarray) -> float:
    """Yaw [rad] (0 = north, clockwise positive) of a body FRD -> NED quaternion."""
    w, x, y, z = (float(v) for v in q_wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def body_yaw_to_ned(
    vec_frd: tuple[float, float, float], yaw_rad: float
) -> tuple[float, float, float]:
    """Rotate a vector given in MAVLink's BODY_NED frame (heading-aligned, z down) into NED."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    x, y, z = vec_frd
    return (c * x - s * y, s * x + c * y, z)


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


# ---------------------------------------------------------------------------------------------
# Mission execution


@dataclass
class _Leg:
    """A straight leg between two NED points flown with a moving position reference."""

    start: np.ndarray
    end: np.ndarray
    end_speed_m_s: float
    yaw_rad: float | None
    s_ref_m: float = 0.0

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def direction(self) -> np.ndarray:
        n = self.length_m
        return (self.end - self.start) / n if n > 1e-9 else np.zeros(3)


@dataclass
class _MissionRun:
    """Progress through the uploaded items."""

    current: int = 0
    phase: str = "idle"  # idle | takeoff | leg | hold | land | done
    leg: _Leg | None = None
    hold_until_s: float | None = None
    hold_forever: bool = False
    speed_m_s: float | None = None
    started: bool = False
    reached: list[int] = field(default_factory=list)


@dataclass(frozen=True, slots=True)
class _FailsafeAction:
    name: str  # none | warn | hold | rtl | land | terminate | disarm


_OBL_ACTIONS = {0: "hold", 1: "hold", 2: "hold", 3: "rtl", 4: "land", 5: "hold",
                6: "terminate", 7: "disarm"}
_DLL_ACTIONS = {0: "none", 1: "hold", 2: "rtl", 3: "land", 5: "terminate", 6: "disarm"}
_GF_ACTIONS = {0: "none", 1: "warn", 2: "hold", 3: "rtl", 4: "terminate", 5: "land"}
# COM_DLL_EXCEPT bits: 0 Mission, 1 Hold, 2 Offboard.
_DLL_EXCEPT_BITS = {FlightMode.MISSION: 1, FlightMode.HOLD: 2, FlightMode.OFFBOARD: 4}


class Autopilot:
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
        # arming and landing
        self._armed = bool(core.armed)
        self._armed_at_s: float | None = None
        self._has_flown = False
        self._landed_since_s: float | None = None
        self._was_landed = True
        # offboard
        self._sp_last_s: float | None = None
        self._sp_stream_start_s: float | None = None
        self._sp_last: Setpoint | None = None
        self.setpoints_received = 0
        # GCS link
        self._gcs_last_s: float | None = None
        self._gcs_lost = False
        # failsafes
        self._failsafe_reason: str | None = None
        self._geofence_breached = False
        self._battery_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency
        self._position_lost = False
        # tasks and mission
        self._task: Any = None
        self._mission: list[MissionItem] = []
        self._run = _MissionRun()
        self._reached_queue: deque[int] = deque(maxlen=256)
        self._last_tick_sim_s: float | None = None
        self.mission_version = 0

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
    def armed(self) -> bool:
        """Motors armed."""
        return self._armed

    @property
    def in_failsafe(self) -> bool:
        """A failsafe action is in force (cleared by the next mode the user commands)."""
        return self._failsafe_reason is not None

    @property
    def failsafe_reason(self) -> str | None:
        """Why the active failsafe fired, or None."""
        return self._failsafe_reason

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

    @property
    def gcs_connected(self) -> bool:
        """A GCS heartbeat arrived within COM_DL_LOSS_T."""
        return self._gcs_last_s is not None and not self._gcs_lost

    @property
    def last_offboard_setpoint(self) -> Setpoint | None:
        """The last offboard setpoint received (whatever the mode)."""
        return self._sp_last

    def prearm_failures(self) -> list[str]:
        """Reasons arming would be denied now (empty when armable)."""
        reasons = []
        core = self.core
        if not core.estimate_valid:
            reasons.append("no valid position estimate")
        bad = sorted(name for name, ok in core.sensors_healthy.items() if not ok)
        if bad:
            gps_only = bad == ["gps"]
            if not (gps_only and int(self._param("COM_ARM_WO_GPS")) == 2):
                reasons.append("sensors unhealthy: " + ", ".join(bad))
        if not core.on_ground:
            reasons.append("vehicle not on ground")
        remaining = getattr(core.battery, "remaining", None)
        if remaining is not None and remaining < self._param("BAT_CRIT_THR"):
            reasons.append(f"battery {100 * remaining:.0f} % below critical threshold")
        if self._mode in (FlightMode.LAND, FlightMode.RTL, FlightMode.TAKEOFF):
            reasons.append(f"mode {self._mode.name} is not armable")
        if self._mode is FlightMode.MISSION and not self._mission:
            reasons.append("mission mode without a mission")
        return reasons

    @property
    def armable(self) -> bool:
        """Pre-arm checks pass (MAV_SYS_STATUS_PREARM_CHECK healthy)."""
        return not self.prearm_failures()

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

    def arm(self, now_s: float, force: bool = False) -> CommandOutcome:
        """Arm after pre-arm checks (skipped with force, PX4's 21196 magic)."""
        if self._armed:
            return ACCEPTED
        if not force:
            failures = self.prearm_failures()
            if self._mode is FlightMode.OFFBOARD and not self._offboard_stream_ok(now_s):
                failures.append("offboard mode without a setpoint stream")
            if failures:
                return self._deny("Arming denied: " + "; ".join(failures))
        self.core.arm()
        self._armed = True
        self._armed_at_s = self.core.t_s
        self._has_flown = False
        self._landed_since_s = None
        self._set_home(self.core.estimate.pos_ned_m)
        self._say(Severity.INFO, "Armed by external command")
        if self._mode is FlightMode.MISSION:
            self._mission_begin()
        return ACCEPTED

    def disarm(self, now_s: float, force: bool = False) -> CommandOutcome:
        """Disarm; in the air only with force (which cuts the motors, like PX4's kill)."""
        if not self._armed:
            return ACCEPTED
        if not force and not self.core.landed:
            return self._deny("Disarming denied: not landed")
        self._do_disarm("Disarmed by external command" if not force else "Kill: motors stopped")
        return ACCEPTED

    def kill(self, now_s: float) -> CommandOutcome:
        """Stop the motors now, in the air or not."""
        return self.disarm(now_s, force=True)

    def takeoff(self, now_s: float, alt_m: float | None = None) -> CommandOutcome:
        """Switch to AUTO_TAKEOFF and climb to ``alt_m`` above home (MIS_TAKEOFF_ALT if None)."""
        if not self._armed:
            return self._deny("Takeoff denied: vehicle not armed")
        if not self.core.estimate_valid:
            return self._deny("Takeoff denied: no valid position estimate")
        target = alt_m
        if target is None or not math.isfinite(target):
            target = self._param("MIS_TAKEOFF_ALT")
        if target <= 0:
            return self._deny(f"Takeoff denied: takeoff altitude {target:.1f} m must be > 0")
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
             yaw_rad: float | None = None) -> CommandOutcome:
        """Fly to a point and hold there (PX4's DO_REPOSITION: Hold at a new position)."""
        if not self._armed or self.core.landed:
            return self._deny("Reposition denied: vehicle not flying")
        if not all(math.isfinite(v) for v in position_ned_m):
            return self._deny("Reposition denied: position not finite")
        return self.hold(now_s, position_ned_m, yaw_rad)

    def rtl(self, now_s: float) -> CommandOutcome:
        """Switch to AUTO_RTL: climb to RTL_RETURN_ALT, fly home, descend, land, disarm."""
        if not self._armed:
            return self._deny("Return denied: vehicle not armed")
        if not self.core.estimate_valid:
            return self._deny("Return denied: no valid position estimate")
        self._enter(FlightMode.RTL)
        self._start_task(self._rtl_task())
        self._say(Severity.INFO, "Returning to launch")
        return ACCEPTED

    def start_mission(self, now_s: float, first_seq: int | None = None) -> CommandOutcome:
        """Switch to AUTO_MISSION (from ``first_seq`` if given); takes off first if landed."""
        if not self._mission:
            return self._deny("Mission denied: no mission uploaded")
        if first_seq is not None:
            if not 0 <= first_seq < len(self._mission):
                return self._deny(f"Mission denied: item {first_seq} out of range")
            self._run.current = first_seq
            self._run.phase = "idle"
        if self._run.phase == "done":
            self._run = _MissionRun(speed_m_s=self._run.speed_m_s)
        self._enter(FlightMode.MISSION)
        if self._armed:
            self._mission_begin()
        return ACCEPTED

    def set_mode(self, now_s: float, main_mode: int, sub_mode: int = 0) -> CommandOutcome:
        """Mode change by PX4 (main, sub) numbers, as DO_SET_MODE requests it."""
        mode = FlightMode.from_px4(main_mode, sub_mode)
        if mode is None:
            return self._deny(f"Mode change denied: unknown mode {main_mode}/{sub_mode}")
        if mode is self._mode and mode is not FlightMode.OFFBOARD:
            return ACCEPTED
        if mode in STICK_MODES:
            return self._deny(
                f"Mode change to {mode.name} denied: no manual control input (RC) in the simulator"
            )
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
        return self._deny(f"Mode change to {mode.name} denied: not available")

    def set_mission(self, items: list[MissionItem]) -> None:
        """Replace the mission (MissionError if not flyable); progress restarts at item 0."""
        validate_mission(items)
        self._mission = list(items)
        self._run = _MissionRun()
        self.mission_version += 1
        if self._mode is FlightMode.MISSION and self._armed and not self.core.landed:
            self._hold_task(None, None)
            self._enter(FlightMode.HOLD)
            self._say(Severity.WARNING, "Mission replaced in flight: holding")

    def clear_mission(self) -> None:
        """Remove the mission; a running mission stops and the vehicle holds."""
        self.set_mission([])

    @property
    def mission_items(self) -> list[MissionItem]:
        """The uploaded mission (a copy)."""
        return list(self._mission)

    def set_mission_current(self, seq: int) -> CommandOutcome:
        """Make item ``seq`` the next one to fly (MISSION_SET_CURRENT)."""
        if not 0 <= seq < len(self._mission):
            return self._deny(f"Set current denied: item {seq} out of range")
        self._run.current = seq
        self._run.phase = "idle"
        self._run.leg = None
        if self._mode is FlightMode.MISSION and self._armed:
            self._mission_begin()
        return ACCEPTED

    @property
    def mission_current(self) -> int:
        """Sequence number of the current mission item (MISSION_CURRENT.seq)."""
        if not self._mission:
            return 0
        return min(self._run.current, len(self._mission) - 1)

    @property
    def mission_state(self) -> MissionState:
        """MISSION_CURRENT.mission_state."""
        if not self._mission:
            return MissionState.NO_MISSION
        if self._run.phase == "done":
            return MissionState.COMPLETE
        if not self._run.started:
            return MissionState.NOT_STARTED
        if self._mode is FlightMode.MISSION:
            return MissionState.ACTIVE
        return MissionState.PAUSED

    def drain_reached(self) -> list[int]:
        """Return and forget the sequence numbers reached since the last call."""
        out = list(self._reached_queue)
        self._reached_queue.clear()
        return out

    def set_mission_speed(self, speed_m_s: float) -> CommandOutcome:
        """Horizontal speed for missions and repositioning (DO_CHANGE_SPEED); <= 0 resets."""
        if not math.isfinite(speed_m_s):
            return self._deny("Speed change denied: not finite")
        self._run.speed_m_s = speed_m_s if speed_m_s > 0 else None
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

    # -- offboard

    def offboard_setpoint(self, now_s: float, sp: Setpoint) -> None:
        """One offboard setpoint arrived; it drives the vehicle while the mode is OFFBOARD."""
        if self._sp_last_s is None or now_s - self._sp_last_s > 1.0 / OFFBOARD_MIN_RATE_HZ:
            self._sp_stream_start_s = now_s
        self._sp_last_s = now_s
        self._sp_last = sp
        self.setpoints_received += 1
        if self._mode is FlightMode.OFFBOARD and self._armed:
            self.core.set_setpoint(sp)

    def _offboard_stream_ok(self, now_s: float) -> bool:
        if self._sp_last_s is None or self._sp_stream_start_s is None:
            return False
        fresh = now_s - self._sp_last_s <= 1.0 / OFFBOARD_MIN_RATE_HZ
        return fresh and (self._sp_last_s - self._sp_stream_start_s) >= OFFBOARD_MIN_STREAM_S

    def _enter_offboard(self, now_s: float) -> CommandOutcome:
        if not self._offboard_stream_ok(now_s):
            if self._sp_last_s is None:
                why = "no setpoints received"
            elif now_s - self._sp_last_s > 1.0 / OFFBOARD_MIN_RATE_HZ:
                why = f"last setpoint {now_s - self._sp_last_s:.1f} s ago"
            else:
                streamed = self._sp_last_s - self._sp_stream_start_s
                why = f"setpoints streaming for only {streamed:.1f} s"
            return self._deny(
                f"Offboard denied: needs setpoints at >= {OFFBOARD_MIN_RATE_HZ:g} Hz for "
                f"{OFFBOARD_MIN_STREAM_S:g} s ({why})"
            )
        sp = self._sp_last
        needs_position = isinstance(sp, VelocitySetpoint | PositionSetpoint)
        if needs_position and not self.core.estimate_valid:
            return self._deny("Offboard denied: no valid position/velocity estimate")
        self._enter(FlightMode.OFFBOARD)
        if self._armed and sp is not None:
            self._start_task(None)
            self.core.set_setpoint(sp)
        return ACCEPTED

    # -- GCS link

    def gcs_heartbeat(self, now_s: float) -> None:
        """A heartbeat from a ground station arrived."""
        if self._gcs_lost:
            self._gcs_lost = False
            self._say(Severity.INFO, "Data link regained")
            if self._failsafe_reason == "datalink":
                self._failsafe_reason = None
        self._gcs_last_s = now_s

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
            return
        self._update_task()
        if self._mode is FlightMode.MISSION:
            self._mission_step(t, dt)
        self._check_offboard_loss(now_s)
        self._check_gcs_link(now_s)
        self._check_position_loss()
        self._check_geofence()
        self._check_battery()

    # -- landing and auto-disarm

    def _update_landing(self, t: float, landed: bool) -> None:
        if not landed:
            if self._was_landed:
                self._say(Severity.INFO, "Takeoff detected")
            self._has_flown = True
            self._landed_since_s = None
            self._was_landed = False
            return
        if not self._was_landed:
            self._say(Severity.INFO, "Landing detected")
            self._was_landed = True
        if self._landed_since_s is None:
            self._landed_since_s = t
        landing_mode = self._mode is FlightMode.LAND or (
            self._mode is FlightMode.MISSION and self._run.phase == "land"
        ) or self._mode is FlightMode.RTL
        if self._has_flown or landing_mode:
            delay = self._param("COM_DISARM_LAND")
            if delay > 0 and t - self._landed_since_s >= delay:
                self._do_disarm("Disarmed after landing")
        else:
            delay = self._param("COM_DISARM_PRFLT")
            if (
                delay > 0
                and self._armed_at_s is not None
                and t - self._armed_at_s >= delay
                and self._mode is not FlightMode.OFFBOARD
                and not (self._mode is FlightMode.MISSION and self._run.phase == "takeoff")
                and not isinstance(self._task, flight_tasks.Takeoff)
            ):
                self._do_disarm("Disarmed: no takeoff after arming")

    def _do_disarm(self, text: str) -> None:
        self.core.disarm()
        self._armed = False
        self._say(Severity.INFO, text)
        self._after_disarm()

    def _after_disarm(self) -> None:
        self._clear_control()
        self._armed_at_s = None
        self._landed_since_s = None
        self._was_landed = True
        if self._mode is FlightMode.MISSION and self._run.phase == "land":
            self._mission_reached(self._run.current)
            self._run.current = len(self._mission)
            self._run.phase = "done"
        if self._mode in (FlightMode.LAND, FlightMode.RTL, FlightMode.TAKEOFF):
            self._enter(FlightMode.HOLD)
        self._failsafe_reason = None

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

    def _rtl_task(self):
        return flight_tasks.ReturnToLaunch(
            home_ned_m=tuple(float(v) for v in self._home_ned),
            return_alt_m=self._param("RTL_RETURN_ALT"),
            descend_alt_m=self._param("RTL_DESCEND_ALT"),
            land_delay_s=self._param("RTL_LAND_DELAY"),
            cruise_m_s=self._cruise_speed(),
        )

    def _update_task(self) -> None:
        task = self._task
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

    # -- failsafes

    def _failsafe(self, reason_key: str, action: str, text: str) -> None:
        """Run a failsafe action; ``reason_key`` names the condition for in_failsafe."""
        if action == "none":
            return
        if action == "warn":
            self._say(Severity.WARNING, text)
            return
        self._say(Severity.CRITICAL, f"Failsafe: {text}, action {action}")
        if action == "hold":
            self.hold(0.0)
        elif action == "rtl":
            if self.rtl(0.0).result is not CommandResult.ACCEPTED:
                self.land(0.0)
        elif action == "land":
            self.land(0.0)
        elif action in ("terminate", "disarm"):
            text = "Flight terminated" if action == "terminate" else "Disarmed by failsafe"
            self._do_disarm(text)
            self._enter(FlightMode.HOLD)  # re-arming must not resume the failed mode
        self._failsafe_reason = reason_key

    def _check_offboard_loss(self, now_s: float) -> None:
        if self._mode is not FlightMode.OFFBOARD or self._sp_last_s is None:
            return
        timeout = self._param("COM_OF_LOSS_T")
        if now_s - self._sp_last_s > timeout:
            action = _OBL_ACTIONS.get(int(self._param("COM_OBL_RC_ACT")), "hold")
            self._failsafe("offboard", action, f"offboard setpoints lost for {timeout:g} s")

    def _check_gcs_link(self, now_s: float) -> None:
        if self._gcs_last_s is None or self._gcs_lost:
            return
        timeout = self._param("COM_DL_LOSS_T")
        if now_s - self._gcs_last_s <= timeout:
            return
        self._gcs_lost = True
        self._say(Severity.WARNING, f"Data link lost: no GCS heartbeat for {timeout:g} s")
        if not self._armed or self.core.landed:
            return
        excepted = int(self._param("COM_DLL_EXCEPT")) & _DLL_EXCEPT_BITS.get(self._mode, 0)
        if excepted:
            return
        action = _DLL_ACTIONS.get(int(self._param("NAV_DLL_ACT")), "none")
        self._failsafe("datalink", action, "GCS data link lost")

    def _check_position_loss(self) -> None:
        valid = bool(self.core.estimate_valid)
        if valid:
            self._position_lost = False
            return
        if self._position_lost or self.core.landed:
            return
        self._position_lost = True
        needs_position = self._mode in (
            FlightMode.HOLD, FlightMode.MISSION, FlightMode.RTL, FlightMode.TAKEOFF
        ) or (self._mode is FlightMode.OFFBOARD
              and isinstance(self._sp_last, VelocitySetpoint | PositionSetpoint))
        if needs_position:
            self._failsafe("position", "land", "position estimate lost")
        else:
            self._say(Severity.WARNING, "Position estimate lost")

    def _check_geofence(self) -> None:
        hor = self._param("GF_MAX_HOR_DIST")
        ver = self._param("GF_MAX_VER_DIST")
        if hor <= 0 and ver <= 0:
            return
        pos = np.asarray(self.core.estimate.pos_ned_m, dtype=float)
        rel = pos - self._home_ned
        dist = float(math.hypot(rel[0], rel[1]))
        height = float(-rel[2])
        breach = (hor > 0 and dist > hor) or (ver > 0 and height > ver)
        if not breach:
            self._geofence_breached = False
            return
        if self._geofence_breached:
            return
        self._geofence_breached = True
        action = _GF_ACTIONS.get(int(self._param("GF_ACTION")), "hold")
        what = (f"{dist:.1f} m from home (max {hor:g} m)" if hor > 0 and dist > hor
                else f"{height:.1f} m above home (max {ver:g} m)")
        self._failsafe("geofence", action, f"geofence breached, {what}")

    def _check_battery(self) -> None:
        remaining = getattr(self.core.battery, "remaining", None)
        if remaining is None:
            return
        level = 0
        if remaining < self._param("BAT_EMERGEN_THR"):
            level = 3
        elif remaining < self._param("BAT_CRIT_THR"):
            level = 2
        elif remaining < self._param("BAT_LOW_THR"):
            level = 1
        if level <= self._battery_level:
            return
        self._battery_level = level
        pct = f"{100 * remaining:.0f} %"
        act = int(self._param("COM_LOW_BAT_ACT"))
        if level == 1:
            self._say(Severity.WARNING, f"Low battery: {pct}")
        elif level == 2:
            action = {2: "land", 3: "rtl"}.get(act, "warn")
            self._failsafe("battery", action, f"critical battery {pct}")
        else:
            action = "land" if act in (2, 3) else "warn"
            if self._mode is not FlightMode.LAND:
                self._failsafe("battery", action, f"emergency battery {pct}")

    # -- mission flight

    def _mission_begin(self) -> None:
        """Start or resume flying the current item (vehicle armed, mode MISSION)."""
        run = self._run
        run.started = True
        if run.current >= len(self._mission):
            run.phase = "done"
            return
        run.phase = "idle"
        run.leg = None
        if self.core.landed and self._mission[run.current].command != NAV_TAKEOFF:
            alt = max(self._param("MIS_TAKEOFF_ALT"), self._first_nav_rel_alt())
            run.phase = "takeoff"
            self._start_task(flight_tasks.Takeoff(alt_m=alt))
            return
        self._start_item()

    def _first_nav_rel_alt(self) -> float:
        for item in self._mission[self._run.current:]:
            if item.command in NAV_COMMANDS and item.command not in (NAV_RETURN_TO_LAUNCH,
                                                                     NAV_DELAY):
                return -(self._item_ned(item)[2] - self._home_ned[2])
        return 0.0

    def _start_item(self) -> None:
        run = self._run
        while run.current < len(self._mission):
            item = self._mission[run.current]
            if item.command not in NAV_COMMANDS:
                speed = item.param2
                if item.command == DO_CHANGE_SPEED and math.isfinite(speed) and speed > 0:
                    run.speed_m_s = speed
                self._mission_reached(run.current)
                run.current += 1
                continue
            break
        if run.current >= len(self._mission):
            self._mission_finished()
            return
        item = self._mission[run.current]
        here = np.asarray(self.core.estimate.pos_ned_m, dtype=float)
        if item.command == NAV_RETURN_TO_LAUNCH:
            self._mission_reached(run.current)
            run.current = len(self._mission)
            run.phase = "done"
            self.rtl(0.0)
            return
        if item.command == NAV_DELAY:
            # wait where the last leg ended (PX4: delay until the next item)
            pos = here if run.leg is None else run.leg.end
            yaw = None if run.leg is None else run.leg.yaw_rad
            run.phase = "hold"
            run.hold_forever = False
            run.hold_until_s = self.core.t_s + max(0.0, item.param1)
            self._start_task(self._make_hold(tuple(float(v) for v in pos), yaw))
            return
        if item.command == NAV_TAKEOFF:
            target_alt = -(self._item_ned(item)[2] - self._home_ned[2])
            if self.core.landed:
                run.phase = "takeoff"
                self._start_task(flight_tasks.Takeoff(alt_m=target_alt))
                return
            target = here.copy()
            target[2] = self._item_ned(item)[2]
        elif item.command == NAV_LAND:
            target = here.copy()
            if _has_latlon(item):
                target[:2] = self._item_ned(item)[:2]
        else:
            target = np.array(self._item_ned(item), dtype=float)
        start = here if run.leg is None else run.leg.end
        yaw = _finite_or_none(math.radians(item.param4)) if item.command in (
            NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM) else None
        horizontal = target[:2] - start[:2]
        if yaw is None and float(np.linalg.norm(horizontal)) > 1.0:
            yaw = math.atan2(horizontal[1], horizontal[0])
        run.leg = _Leg(start=np.array(start, float), end=target,
                       end_speed_m_s=self._leg_end_speed(run.current, target), yaw_rad=yaw)
        # start the reference at the vehicle's projection onto the leg
        d = run.leg.direction
        run.leg.s_ref_m = float(np.clip(np.dot(here - run.leg.start, d), 0.0, run.leg.length_m))
        run.phase = "leg"
        run.hold_until_s = None
        run.hold_forever = False
        self._start_task(None)

    def _leg_end_speed(self, seq: int, target: np.ndarray) -> float:
        """Speed to pass a waypoint with: 0 to stop, else limited by the turn angle."""
        item = self._mission[seq]
        if item.command != NAV_WAYPOINT or item.param1 > 0 or not item.autocontinue:
            return 0.0
        for nxt in self._mission[seq + 1:]:
            if nxt.command in NAV_COMMANDS:
                if nxt.command not in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM):
                    return 0.0
                run = self._run
                start = np.asarray(self.core.estimate.pos_ned_m) if run.leg is None else run.leg.end
                a = target - start
                b = np.asarray(self._item_ned(nxt)) - target
                na, nb = np.linalg.norm(a), np.linalg.norm(b)
                if na < 1e-6 or nb < 1e-6:
                    return 0.0
                cos_turn = float(np.dot(a, b) / (na * nb))
                return self._cruise_speed() * max(0.0, cos_turn) ** 2
        return 0.0

    def _mission_step(self, t: float, dt: float) -> None:
        run = self._run
        if run.phase == "takeoff":
            if self._task is not None and getattr(self._task, "done", False):
                if self._mission[run.current].command == NAV_TAKEOFF:
                    self._mission_reached(run.current)
                    run.current += 1
                self._start_item()
            return
        if run.phase == "leg":
            self._fly_leg(t, dt)
        elif (
            run.phase == "hold"
            and not run.hold_forever
            and run.hold_until_s is not None
            and t >= run.hold_until_s
        ):
            self._mission_advance()

    def _fly_leg(self, t: float, dt: float) -> None:
        run = self._run
        leg = run.leg
        item = self._mission[run.current]
        est = self.core.estimate
        pos = np.asarray(est.pos_ned_m, dtype=float)
        d = leg.direction
        length = leg.length_m
        cruise = self._cruise_speed()
        # speed limit along the leg from the horizontal and vertical auto limits
        horiz = math.hypot(d[0], d[1])
        limit = cruise / horiz if horiz > 1e-6 else math.inf
        if d[2] < -1e-6:
            limit = min(limit, self._param("MPC_Z_V_AUTO_UP") / -d[2])
        elif d[2] > 1e-6:
            limit = min(limit, self._param("MPC_Z_V_AUTO_DN") / d[2])
        if not math.isfinite(limit):
            limit = cruise
        acc = 0.5 * self._param("MPC_ACC_HOR")
        remaining = max(0.0, length - leg.s_ref_m)
        v = min(limit, math.sqrt(leg.end_speed_m_s ** 2 + 2.0 * acc * remaining))
        s_vehicle = float(np.dot(pos - leg.start, d))
        lead = max(1.0, v)
        leg.s_ref_m = min(length, leg.s_ref_m + v * dt, max(s_vehicle, 0.0) + lead)
        ref = leg.start + d * leg.s_ref_m
        vel_ff = d * v if leg.s_ref_m < length else d * leg.end_speed_m_s
        self.core.set_setpoint(
            PositionSetpoint(
                pos_ned_m=tuple(float(x) for x in ref),
                vel_ned_m_s=tuple(float(x) for x in vel_ff),
                yaw_rad=leg.yaw_rad,
            )
        )
        # acceptance
        err = leg.end - pos
        radius = item.param2 if (item.command == NAV_WAYPOINT and math.isfinite(item.param2)
                                 and item.param2 > 0) else self._param("NAV_ACC_RAD")
        if item.command in (NAV_LAND, NAV_TAKEOFF, NAV_LOITER_TIME, NAV_LOITER_UNLIM):
            radius = min(radius, 1.0)
        alt_ok = abs(err[2]) <= self._param("NAV_MC_ALT_RAD")
        if leg.s_ref_m >= length - 1e-6 and math.hypot(err[0], err[1]) <= radius and alt_ok:
            self._leg_reached(t)

    def _leg_reached(self, t: float) -> None:
        run = self._run
        item = self._mission[run.current]
        if item.command == NAV_LAND:
            run.phase = "land"
            self._start_task(flight_tasks.Land(position_ne_m=(float(run.leg.end[0]),
                                                              float(run.leg.end[1]))))
            return
        hold_s = item.param1 if item.command in (NAV_WAYPOINT, NAV_LOITER_TIME) else 0.0
        if item.command == NAV_LOITER_UNLIM or hold_s > 0 or not item.autocontinue:
            self._mission_reached(run.current)
            run.phase = "hold"
            run.hold_forever = item.command == NAV_LOITER_UNLIM or not item.autocontinue
            run.hold_until_s = t + max(0.0, hold_s)
            leg = run.leg
            self._start_task(self._make_hold(tuple(float(v) for v in leg.end), leg.yaw_rad))
            return
        self._mission_reached(run.current)
        run.current += 1
        self._start_item()

    def _mission_advance(self) -> None:
        run = self._run
        if self._mission[run.current].command == NAV_DELAY:
            self._mission_reached(run.current)
        run.current += 1
        self._start_item()

    def _mission_finished(self) -> None:
        run = self._run
        run.phase = "done"
        run.current = len(self._mission)
        self._say(Severity.INFO, "Mission finished")
        if self._armed and not self.core.landed:
            pos = None if run.leg is None else tuple(float(v) for v in run.leg.end)
            self._hold_task(pos, None if run.leg is None else run.leg.yaw_rad)
        run.leg = None

    def _mission_reached(self, seq: int) -> None:
        if seq not in self._run.reached:
            self._run.reached.append(seq)
        self._reached_queue.append(seq)

    # -- conversions and parameters

    def _item_ned(self, item: MissionItem) -> tuple[float, float, float]:
        """NED of a global mission item: AMSL frames use the origin, relative ones home."""
        if _has_latlon(item):
            n, e, _ = geodetic_to_ned(self.origin, item.lat_deg, item.lon_deg, self.origin.alt_m)
        else:
            n, e = float(self._home_ned[0]), float(self._home_ned[1])
        if item.frame in _AMSL_FRAMES:
            down = self.origin.alt_m - item.alt_m
        else:
            down = float(self._home_ned[2]) - item.alt_m
        return n, e, down

    def _cruise_speed(self) -> float:
        speed = self._run.speed_m_s
        if speed is None:
            speed = self._param("MPC_XY_CRUISE")
        return min(speed, self._param("MPC_XY_VEL_MAX"))

    def _param(self, name: str) -> float:
        """Live value of a PX4 parameter; PX4's default when the vehicle's set lacks it."""
        if name in self.params:
            return float(self.params.get(name))
        meta = PARAM_META.get(name)
        if meta is not None:
            return float(meta.default)
        raise KeyError(f"autopilot needs parameter {name!r}, absent from the vehicle's parameters")
