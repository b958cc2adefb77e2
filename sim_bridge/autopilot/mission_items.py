"""Mission items as PX4 multicopter missions take them: commands, frames, validation, verdicts.

A ``MissionItem`` has MISSION_ITEM_INT meaning (lat/lon in degrees). ``validate_mission``
refuses, with the MAV_MISSION_RESULT PX4 would send, what a PX4 multicopter would not fly.
``MissionState`` is MISSION_CURRENT.mission_state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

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
AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
"""Frames whose altitude is AMSL (the origin's datum); the others are relative to home."""
RELATIVE_FRAMES = frozenset(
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



class MissionUploadError(ValueError):
    """A mission is not flyable; ``result`` is the MAV_MISSION_RESULT, ``seq`` the item."""

    def __init__(self, result: MissionResult, seq: int, message: str):
        super().__init__(f"mission item {seq}: {message}")
        self.result = result
        self.seq = seq


def validate_mission(items: list[MissionItem]) -> None:
    """Raise MissionUploadError for the first item PX4's multicopter mission check would refuse."""
    for i, item in enumerate(items):
        if item.seq != i:
            raise MissionUploadError(
                MissionResult.INVALID_SEQUENCE, i, f"seq {item.seq} at index {i}"
            )
        if item.command == NAV_LOITER_TURNS:
            raise MissionUploadError(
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
                    raise MissionUploadError(
                        MissionResult.INVALID_PARAM1, i, "delay must be >= 0 s"
                    )
                continue
            if item.frame not in AMSL_FRAMES | RELATIVE_FRAMES:
                raise MissionUploadError(
                    MissionResult.UNSUPPORTED_FRAME,
                    i,
                    f"frame {item.frame} unsupported (PX4 missions use global frames 0, 3, 5, 6)",
                )
            if not (math.isfinite(item.alt_m)):
                raise MissionUploadError(MissionResult.INVALID_PARAM7, i, "altitude is not finite")
            needs_position = item.command != NAV_TAKEOFF
            has_position = has_latlon(item)
            if needs_position and item.command != NAV_LAND and not has_position:
                raise MissionUploadError(
                    MissionResult.INVALID_PARAM5_X, i, "latitude/longitude missing or invalid"
                )
            if has_position and not (-90 <= item.lat_deg <= 90):
                raise MissionUploadError(MissionResult.INVALID_PARAM5_X, i, "latitude out of range")
            if has_position and not (-180 <= item.lon_deg <= 180):
                raise MissionUploadError(
                    MissionResult.INVALID_PARAM6_Y, i, "longitude out of range"
                )
            if item.command == NAV_LOITER_TIME and not (
                math.isfinite(item.param1) and item.param1 >= 0
            ):
                raise MissionUploadError(
                    MissionResult.INVALID_PARAM1, i, "loiter time must be >= 0 s"
                )
        elif item.command not in SKIPPED_COMMANDS:
            raise MissionUploadError(
                MissionResult.UNSUPPORTED, i, f"command {item.command} is not supported"
            )



def has_latlon(item: MissionItem) -> bool:
    """True when the item carries a usable latitude/longitude (finite, not 0/0)."""
    return (
        math.isfinite(item.lat_deg)
        and math.isfinite(item.lon_deg)
        and not (item.lat_deg == 0.0 and item.lon_deg == 0.0)
    )

