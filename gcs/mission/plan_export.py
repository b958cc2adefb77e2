"""Our mission files (`streamline.mission/1`) -> QGroundControl `.plan` documents (pure).

Take-off above home, a waypoint at each line end, LOITER_TIME for hovers, LOITER_TURNS for
horizontal circles (preceded by a waypoint at the circle start), DO_CHANGE_SPEED where a
segment overrides the speed, NAV_LAND at the last point when the mission finishes with
"land"; the geofence as a circle around home plus its polygon (the altitude band has no
.plan form: PX4 keeps it in GF_MAX_VER_DIST). Altitudes are relative to home (frame 3);
local NED -> geodetic goes through :mod:`contract.geodetic` about the export origin, which
:func:`export_origin` picks (given values, else the mission's home, else PX4 SITL's home).
"""

from __future__ import annotations

import math
from typing import Any

from contract.geodetic import GeodeticError, GeodeticOrigin, default_origin, ned_to_geodetic
from gcs.mission.plan_format import (
    DEFAULT_SPEED_M_S,
    MAV_AUTOPILOT_PX4,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_MISSION,
    MAV_TYPE_HEXAROTOR,
    SAME_POINT_M,
    PlanFormatError,
    Vec3,
    circle_point,
)
from gcs.mission.validation import Problem


def export_origin(
    mission: dict[str, Any],
    lat_deg: float | None = None,
    lon_deg: float | None = None,
    alt_m: float | None = None,
) -> GeodeticOrigin:
    """The .plan home: each of latitude [deg], longitude [deg], AMSL altitude [m] from the
    given value, else the mission's ``home``, else PX4 SITL's default home.

    Raises PlanFormatError located at the source of a bad value: ``lat`` / ``lon`` / ``alt``
    for a given value, ``home.lat_deg`` ... for the mission's (an origin must lie strictly
    between the poles, which a mission's home need not).
    """
    home = mission.get("home") if isinstance(mission.get("home"), dict) else {}
    base = default_origin()
    parts: list[tuple[float, str]] = []
    for given, key, query, fallback in (
        (lat_deg, "lat_deg", "lat", base.lat_deg),
        (lon_deg, "lon_deg", "lon", base.lon_deg),
        (alt_m, "alt_m", "alt", base.alt_m),
    ):
        if given is not None:
            parts.append((float(given), query))
        elif home.get(key) is not None:
            parts.append((float(home[key]), f"home.{key}"))
        else:
            parts.append((fallback, f"home.{key}"))
    (lat, lat_loc), (lon, lon_loc), (alt, alt_loc) = parts
    try:
        return GeodeticOrigin(lat, lon, alt)
    except GeodeticError as e:
        if not (math.isfinite(lat) and -90.0 < lat < 90.0):
            where = lat_loc
        elif not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
            where = lon_loc
        else:
            where = alt_loc
        raise PlanFormatError([Problem(where, str(e).removeprefix("origin: "))]) from None


def _plan_item(
    seq: int, command: int, params: list[float | None], frame: int = MAV_FRAME_GLOBAL_RELATIVE_ALT
) -> dict[str, Any]:
    item: dict[str, Any] = {
        "autoContinue": True,
        "command": command,
        "doJumpId": seq,
        "frame": frame,
        "params": params,
        "type": "SimpleItem",
    }
    if frame != MAV_FRAME_MISSION:
        item.update({"AMSLAltAboveTerrain": None, "Altitude": params[6], "AltitudeMode": 1})
    return item


def mission_to_plan(mission: dict[str, Any], origin: GeodeticOrigin) -> dict[str, Any]:
    """Convert our (validated) mission dict into a QGroundControl .plan document.

    Altitudes are relative to home (frame 3); `origin` is written as plannedHomePosition.
    Raises PlanFormatError for segments a .plan cannot express (tilted circles).
    """
    defaults = mission.get("defaults") or {}
    default_speed = float(defaults.get("speed", DEFAULT_SPEED_M_S))
    segments = mission.get("segments") or []
    problems: list[Problem] = []
    items: list[dict[str, Any]] = []
    current: Vec3 | None = None
    speed_now = default_speed

    def geo(p: Vec3) -> tuple[float, float, float]:
        lat, lon, alt = ned_to_geodetic(origin, p[0], p[1], p[2])
        return lat, lon, alt - origin.alt_m

    def add(command: int, params: list[float | None], frame: int = MAV_FRAME_GLOBAL_RELATIVE_ALT):
        items.append(_plan_item(len(items) + 1, command, params, frame))

    def waypoint(p: Vec3) -> None:
        nonlocal current
        if current is None:
            add(MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, None, origin.lat_deg, origin.lon_deg, -p[2]])
        if current is None or math.dist(current, p) > SAME_POINT_M:
            lat, lon, alt = geo(p)
            add(MAV_CMD_NAV_WAYPOINT, [0.0, 0.0, 0.0, None, lat, lon, alt])
        current = p

    def set_speed(seg: dict[str, Any]) -> None:
        nonlocal speed_now
        want = float(seg.get("speed", default_speed) if seg.get("speed") is not None
                     else default_speed)
        if abs(want - speed_now) > 1e-9:
            add(MAV_CMD_DO_CHANGE_SPEED, [1.0, want, -1.0, 0.0, 0.0, 0.0, 0.0], MAV_FRAME_MISSION)
            speed_now = want

    for i, seg in enumerate(segments):
        kind = seg.get("type")
        if kind == "line":
            start = tuple(map(float, seg["start"]))
            end = tuple(map(float, seg["end"]))
            waypoint(start)
            set_speed(seg)
            waypoint(end)
        elif kind == "hover":
            p = tuple(map(float, seg["position"]))
            waypoint(p)
            lat, lon, alt = geo(p)
            add(MAV_CMD_NAV_LOITER_TIME, [float(seg["duration_s"]), 0.0, 0.0, None, lat, lon, alt])
        elif kind == "circle":
            normal = seg.get("normal")
            if normal is not None and (abs(normal[0]) > 1e-9 or abs(normal[1]) > 1e-9):
                problems.append(
                    Problem(f"segments[{i}]", "a tilted circle has no .plan equivalent")
                )
                continue
            center = tuple(map(float, seg["center"]))
            radius_m = float(seg["radius"])
            if seg.get("arc_deg") is not None:
                turns = float(seg["arc_deg"]) / 360.0
            else:
                turns = float(seg.get("turns") or 1.0)
            bearing = math.radians(float(seg.get("start_bearing_deg", 0.0)))
            cw = seg.get("direction", "cw") == "cw"
            if normal is not None and float(normal[2]) > 0.0:
                # Plane normal pointing down: bearings and direction are as seen from below;
                # seen from above (as .plan loiters are) both are mirrored.
                bearing, cw = -bearing, not cw
            waypoint(circle_point(center, radius_m, bearing))
            set_speed(seg)
            lat, lon, alt = geo(center)
            add(
                MAV_CMD_NAV_LOITER_TURNS,
                [turns, 0.0, radius_m if cw else -radius_m, None, lat, lon, alt],
            )
            sweep = 2.0 * math.pi * turns * (1.0 if cw else -1.0)
            current = circle_point(center, radius_m, bearing + sweep)
        else:
            problems.append(Problem(f"segments[{i}].type", f"unknown segment type {kind!r}"))
    if problems:
        raise PlanFormatError(problems)
    if current is not None and mission.get("finish", "land") == "land":
        lat, lon, _ = geo(current)
        add(MAV_CMD_NAV_LAND, [0.0, 0.0, 0.0, None, lat, lon, 0.0])

    fence_polygons: list[dict[str, Any]] = []
    fence_circles: list[dict[str, Any]] = []
    fence = mission.get("geofence")
    if isinstance(fence, dict):
        if fence.get("max_horizontal_m"):
            fence_circles.append({
                "circle": {"center": [origin.lat_deg, origin.lon_deg],
                           "radius": float(fence["max_horizontal_m"])},
                "inclusion": True,
                "version": 1,
            })
        if fence.get("polygon"):
            poly = []
            for n, e in fence["polygon"]:
                lat, lon, _ = ned_to_geodetic(origin, float(n), float(e), 0.0)
                poly.append([lat, lon])
            fence_polygons.append({"inclusion": True, "polygon": poly, "version": 1})

    return {
        "fileType": "Plan",
        "geoFence": {"circles": fence_circles, "polygons": fence_polygons, "version": 2},
        "groundStation": "Streamline GCS",
        "mission": {
            "cruiseSpeed": default_speed,
            "firmwareType": MAV_AUTOPILOT_PX4,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": default_speed,
            "items": items,
            "plannedHomePosition": [origin.lat_deg, origin.lon_deg, origin.alt_m],
            "vehicleType": MAV_TYPE_HEXAROTOR,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
