"""The QGroundControl `.plan` vocabulary shared by import and export (pure, no I/O).

A `.plan` file is QGC's JSON mission document: `mission.items` (MAVLink mission commands
with 7 params each, positions as latitude [deg], longitude [deg], altitude [m]),
`mission.plannedHomePosition` ([lat, lon, AMSL alt]), `geoFence` (circles and polygons in
lat/lon) and `rallyPoints`. Conversion to our mission files (`streamline.mission/1`, local
NED metres about home) is in :mod:`gcs.mission.plan_import` and
:mod:`gcs.mission.plan_export`; geodetic <-> NED goes through :mod:`contract.geodetic` with
home as the origin. Problems are :class:`gcs.mission.validation.Problem` s located in the
file (``mission.items[3].params[6]``), raised together as :class:`PlanFormatError`.
"""

from __future__ import annotations

import math
from typing import Any

from gcs.mission.validation import ProblemsError

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_LOITER_TURNS = 18
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_CHANGE_SPEED = 178

MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
RELATIVE_FRAMES = {MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
AMSL_FRAMES = {MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT}

MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_HEXAROTOR = 13
DEFAULT_SPEED_M_S = 0.2
"""Our default eta_trav [m/s] (the thesis's), used instead of the plan's hoverSpeed unless
plan speeds are asked for."""
FENCE_MAX_ALTITUDE_M = 120.0
"""max_altitude_m given to an imported fence (.plan fences have no altitude band) [m]."""
SAME_POINT_M = 1e-3
"""Points closer than this are the same point (no zero-length line) [m]."""

Vec3 = tuple[float, float, float]

class PlanFormatError(ProblemsError, ValueError):
    """The file cannot be converted; ``problems`` lists every reason with its location."""

    subject = ".plan conversion"


def num(value: Any) -> float | None:
    """A finite float, or None for null / NaN / non-numbers."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def circle_point(center: Vec3, radius_m: float, bearing_rad: float) -> Vec3:
    """Point on a horizontal circle [m, NED] at a bearing (0 = north of the centre,
    clockwise as seen from above)."""
    return (
        center[0] + radius_m * math.cos(bearing_rad),
        center[1] + radius_m * math.sin(bearing_rad),
        center[2],
    )
