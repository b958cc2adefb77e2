"""The PX4-like autopilot (modes, failsafes, missions) over the simulator core.

``Autopilot`` is the room's entry point; the MAVLink endpoint and the GCS's in-process
adapter both drive this one implementation. Modules: ``modes`` (the mode machine, tasks,
the periodic tick), ``arming`` (pre-arm checks, arm/disarm, auto-disarm), ``offboard`` (the
setpoint stream and the entry rule), ``failsafes``, ``fence_rally`` (the uploaded geofence and
rally points; pure geometry in ``geofence``, Return's target in ``rtl_destination``),
``mission_flight``, ``mission_items`` (items, validation, verdicts), ``outcomes`` (command
results, STATUSTEXT severities).
"""

from sim_bridge.autopilot.mission_items import (
    DO_CHANGE_SPEED,
    NAV_COMMANDS,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
    MissionResult,
    MissionState,
    MissionUploadError,
    validate_mission,
)
from sim_bridge.autopilot.modes import Autopilot, SimCoreLike
from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome, CommandResult, Severity

__all__ = [
    "ACCEPTED",
    "DO_CHANGE_SPEED",
    "NAV_COMMANDS",
    "NAV_DELAY",
    "NAV_LAND",
    "NAV_LOITER_TIME",
    "NAV_LOITER_TURNS",
    "NAV_LOITER_UNLIM",
    "NAV_RETURN_TO_LAUNCH",
    "NAV_TAKEOFF",
    "NAV_WAYPOINT",
    "Autopilot",
    "CommandOutcome",
    "CommandResult",
    "MissionItem",
    "MissionResult",
    "MissionState",
    "MissionUploadError",
    "Severity",
    "SimCoreLike",
    "validate_mission",
]
