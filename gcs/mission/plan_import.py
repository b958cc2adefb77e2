"""QGroundControl `.plan` documents -> our mission file dicts (`streamline.mission/1`).

Pure data conversion: no I/O. Geodetic -> local NED goes through `contract.geodetic` with the
plan's `plannedHomePosition` as the origin (so home is local (0, 0, 0) and a relative
altitude `h` becomes down = -h). A coordinate the projection refuses (a latitude outside
[-90, 90], a home at a pole) is a located problem like any other.

Import mapping (QGC SimpleItems, in order; "the current point" starts unset):
- NAV_TAKEOFF (22): no segment: the runner takes off and flies to the path start itself, so
  the path starts at the first positioned item after it.
- NAV_WAYPOINT (16): a line from the current point to the waypoint (the first positioned item
  only sets the current point); a hold time param1 > 0 adds a hover there.
- NAV_LOITER_TIME (19): as a waypoint, then a hover of param1 seconds.
- NAV_LOITER_TURNS (18): a circle around the item position, radius |param3|, param1 turns,
  clockwise when param3 >= 0 (MAVLink convention); the circle starts at the bearing of the
  current point seen from the centre and a line joins the current point to that entry point.
- NAV_RETURN_TO_LAUNCH (20): a line back above home at the current altitude.
- NAV_LAND (21): a line to the landing position at the current altitude; the mission ends
  there with `finish: "land"` (RTL too); without either it ends with `finish: "hold"`.
  Later items are ignored.
- DO_CHANGE_SPEED (178): per-segment `speed` for what follows (only with `use_plan_speeds`).
- Other DO_* / condition items are ignored and listed in the notes; ComplexItems (surveys,
  scans), NAV_LOITER_UNLIM and other navigation commands are errors.
Altitude frames: 3/6 (relative to home) and 0/5 (AMSL, made relative with the home altitude).
plannedHomePosition becomes the mission's `home`. geoFence: an inclusion circle around home
becomes `max_horizontal_m`, the first inclusion polygon the `polygon`; .plan fences have no
altitude band, so `max_altitude_m` is set to FENCE_MAX_ALTITUDE_M (and noted).

The reverse is :mod:`gcs.mission.plan_export`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

from contract.geodetic import GeodeticError, GeodeticOrigin, geodetic_to_ned
from gcs.mission.io import mission_from_dict, mission_to_dict
from gcs.mission.model import Mission
from gcs.mission.plan_format import (
    AMSL_FRAMES,
    DEFAULT_SPEED_M_S,
    FENCE_MAX_ALTITUDE_M,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    RELATIVE_FRAMES,
    SAME_POINT_M,
    PlanFormatError,
    Vec3,
    circle_point,
    num,
)
from gcs.mission.plan_shape import plan_shape_problems
from gcs.mission.validation import Problem


@dataclass
class PlanImport:
    """Result of an import: our mission dict, the origin used, and what was not carried over."""

    mission: dict[str, Any]
    origin: GeodeticOrigin
    notes: list[str] = field(default_factory=list)


def _to_ned(
    origin: GeodeticOrigin, loc: str, lat: float, lon: float, alt_m: float,
    problems: list[Problem],
) -> Vec3 | None:
    """geodetic_to_ned about ``origin``, or None with a problem at ``loc`` if refused."""
    try:
        return geodetic_to_ned(origin, lat, lon, alt_m)
    except GeodeticError as e:
        problems.append(Problem(loc, str(e).removeprefix("position: ")))
        return None


def _home_origin(plan_mission: dict[str, Any], problems: list[Problem]) -> GeodeticOrigin:
    home = plan_mission.get("plannedHomePosition")
    loc = "mission.plannedHomePosition"
    if not isinstance(home, list) or len(home) != 3:
        problems.append(Problem(loc, "must be [latitude, longitude, AMSL altitude]"))
        return GeodeticOrigin(0.0, 0.0, 0.0)
    lat, lon, alt = (num(v) for v in home)
    if lat is None or lon is None:
        problems.append(Problem(loc, "latitude and longitude must be numbers"))
        return GeodeticOrigin(0.0, 0.0, 0.0)
    try:
        return GeodeticOrigin(lat, lon, alt if alt is not None else 0.0)
    except ValueError as e:
        problems.append(Problem(loc, str(e)))
        return GeodeticOrigin(0.0, 0.0, 0.0)


class _Importer:
    """Walks the SimpleItems keeping the current point and the segments built so far."""

    def __init__(self, origin: GeodeticOrigin, use_plan_speeds: bool) -> None:
        self.origin = origin
        self.use_plan_speeds = use_plan_speeds
        self.segments: list[dict[str, Any]] = []
        self.problems: list[Problem] = []
        self.notes: list[str] = []
        self.current: Vec3 | None = None
        self.speed_m_s: float | None = None
        self.ended_at: int | None = None
        self.lands = False

    def _add(self, seg: dict[str, Any]) -> None:
        if self.speed_m_s is not None and seg["type"] != "hover":
            seg["speed"] = self.speed_m_s
        self.segments.append(seg)

    def _line_to(self, p: Vec3) -> None:
        if self.current is not None and math.dist(self.current, p) > SAME_POINT_M:
            self._add({"type": "line", "start": list(self.current), "end": list(p)})
        self.current = p

    def _position(self, loc: str, item: dict[str, Any], params: list[Any]) -> Vec3 | None:
        """The item's local NED position, or None (problem recorded) if it has none."""
        frame = item.get("frame")
        lat, lon, alt = num(params[4]), num(params[5]), num(params[6])
        if frame not in RELATIVE_FRAMES | AMSL_FRAMES:
            self.problems.append(
                Problem(
                    f"{loc}.frame",
                    f"frame {frame!r} is not supported: use 3 (relative to home) or 0 (AMSL)",
                )
            )
            return None
        if alt is None:
            self.problems.append(Problem(f"{loc}.params[6]", "altitude must be a number"))
            return None
        alt_amsl_m = alt + self.origin.alt_m if frame in RELATIVE_FRAMES else alt
        if lat is None or lon is None or (lat == 0.0 and lon == 0.0):
            # No horizontal position (typical of take-off): straight above the current point.
            n, e = (self.current[0], self.current[1]) if self.current else (0.0, 0.0)
            return n, e, -(alt_amsl_m - self.origin.alt_m)
        return _to_ned(self.origin, f"{loc}.params[4]", lat, lon, alt_amsl_m, self.problems)

    def item(self, i: int, item: Any) -> None:
        loc = f"mission.items[{i}]"
        if not isinstance(item, dict):
            self.problems.append(Problem(loc, "must be an object"))
            return
        kind = item.get("type")
        if kind == "ComplexItem":
            what = item.get("complexItemType", "complex item")
            self.problems.append(
                Problem(
                    loc,
                    f"{what} has no path equivalent here; convert it to waypoints in "
                    "QGroundControl first",
                )
            )
            return
        if kind != "SimpleItem":
            self.problems.append(Problem(f"{loc}.type", f"unknown item type {kind!r}"))
            return
        if self.ended_at is not None:
            self.notes.append(f"{loc}: ignored, after NAV_LAND at mission.items[{self.ended_at}]")
            return
        command = item.get("command")
        params = item.get("params")
        if not isinstance(params, list) or len(params) != 7:
            self.problems.append(Problem(f"{loc}.params", "must be a list of 7 values"))
            return
        p1, p2, p3 = num(params[0]), num(params[1]), num(params[2])

        if command == MAV_CMD_DO_CHANGE_SPEED:
            if p2 is None or p2 < 0:
                self.notes.append(f"{loc}: DO_CHANGE_SPEED without a speed, ignored")
            elif self.use_plan_speeds:
                self.speed_m_s = p2
            else:
                self.notes.append(
                    f"{loc}: DO_CHANGE_SPEED {p2:g} m/s not applied (import with plan speeds)"
                )
            return
        if command in (MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_TIME):
            p = self._position(loc, item, params)
            if p is None:
                return
            if command == MAV_CMD_NAV_TAKEOFF:
                return
            self._line_to(p)
            hold_s = p1 or 0.0
            if hold_s < 0:
                self.problems.append(Problem(f"{loc}.params[0]", "hold time must be >= 0"))
            elif hold_s > 0 or command == MAV_CMD_NAV_LOITER_TIME:
                self._add({"type": "hover", "position": list(p), "duration_s": hold_s})
            return
        if command == MAV_CMD_NAV_LOITER_TURNS:
            self._loiter_turns(loc, item, params, p1, p3)
            return
        if command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            d = self.current[2] if self.current else 0.0
            self._line_to((0.0, 0.0, d))
            self.lands = True
            self.notes.append(f"{loc}: RETURN_TO_LAUNCH became a line back above home")
            return
        if command == MAV_CMD_NAV_LAND:
            lat, lon = num(params[4]), num(params[5])
            if self.current is not None and lat and lon:
                p = _to_ned(self.origin, f"{loc}.params[4]", lat, lon, self.origin.alt_m,
                            self.problems)
                if p is not None:
                    self._line_to((p[0], p[1], self.current[2]))
            self.ended_at = i
            self.lands = True
            return
        if command == MAV_CMD_NAV_LOITER_UNLIM:
            self.problems.append(
                Problem(loc, "NAV_LOITER_UNLIM never ends; use NAV_LOITER_TIME instead")
            )
            return
        if isinstance(command, int) and command < 100:
            self.problems.append(
                Problem(f"{loc}.command", f"navigation command {command} is not supported")
            )
            return
        self.notes.append(f"{loc}: command {command} ignored (no path meaning)")

    def _loiter_turns(
        self, loc: str, item: dict[str, Any], params: list[Any], turns: float | None,
        radius_signed: float | None,
    ) -> None:
        center = self._position(loc, item, params)
        if center is None:
            return
        if radius_signed is None or radius_signed == 0.0:
            self.problems.append(Problem(f"{loc}.params[2]", "loiter radius must be != 0"))
            return
        if turns is None or turns <= 0:
            self.problems.append(Problem(f"{loc}.params[0]", "turns must be > 0"))
            return
        radius_m = abs(radius_signed)
        cw = radius_signed > 0
        bearing = 0.0
        if self.current is not None:
            dn, de = self.current[0] - center[0], self.current[1] - center[1]
            if math.hypot(dn, de) > SAME_POINT_M:
                bearing = math.atan2(de, dn)
        entry = circle_point(center, radius_m, bearing)
        self._line_to(entry)
        self._add(
            {
                "type": "circle",
                "center": list(center),
                "radius": radius_m,
                "start_bearing_deg": math.degrees(bearing) % 360.0,
                "turns": turns,
                "direction": "cw" if cw else "ccw",
            }
        )
        sweep = 2.0 * math.pi * turns * (1.0 if cw else -1.0)
        self.current = circle_point(center, radius_m, bearing + sweep)


def plan_to_mission(
    plan: Any, *, name: str | None = None, use_plan_speeds: bool = False
) -> PlanImport:
    """Convert a parsed .plan JSON document into our mission dict (local NED about home).

    Raises PlanFormatError listing every problem with its location. The result is not yet
    validated as a mission: pass it through `gcs.mission` validation.
    """
    problems: list[Problem] = []
    if not isinstance(plan, dict):
        raise PlanFormatError([Problem("(file)", "a .plan file is a JSON object")])
    shape = plan_shape_problems(plan)  # every container the importer walks, checked first
    if shape:
        raise PlanFormatError(shape)
    if plan.get("fileType") != "Plan":
        problems.append(Problem("fileType", 'must be "Plan" (a QGroundControl plan file)'))
    plan_mission = plan.get("mission")
    if not isinstance(plan_mission, dict):
        problems.append(Problem("mission", "missing or not an object"))
        raise PlanFormatError(problems)
    origin = _home_origin(plan_mission, problems)
    items = plan_mission.get("items")
    if not isinstance(items, list):
        problems.append(Problem("mission.items", "missing or not a list"))
        raise PlanFormatError(problems)

    imp = _Importer(origin, use_plan_speeds)
    for i, item in enumerate(items):
        imp.item(i, item)
    problems.extend(imp.problems)
    notes = imp.notes
    fence_notes: list[str] = []  # listed after the speed notes
    fence = _import_geofence(plan.get("geoFence"), origin, fence_notes, problems)
    if not problems and not imp.segments:
        problems.append(
            Problem("mission.items", "no path: the plan needs at least two positioned items")
        )
    if problems:
        raise PlanFormatError(problems)

    defaults: dict[str, Any] = {"speed": DEFAULT_SPEED_M_S}
    plan_speed = num(plan_mission.get("hoverSpeed"))
    if plan_speed is not None and plan_speed > 0:
        if use_plan_speeds:
            defaults["speed"] = plan_speed
        else:
            notes.append(
                f"mission.hoverSpeed {plan_speed:g} m/s not applied; default speed "
                f"{DEFAULT_SPEED_M_S} m/s (import with plan speeds to use it)"
            )
    mission: dict[str, Any] = {
        "schema": "streamline.mission/1",
        "name": name or "imported plan",
        "defaults": defaults,
        "segments": imp.segments,
        "home": {"lat_deg": origin.lat_deg, "lon_deg": origin.lon_deg, "alt_m": origin.alt_m},
        "finish": "land" if imp.lands else "hold",
    }
    notes.extend(fence_notes)
    if fence is not None:
        mission["geofence"] = fence
    rally = (plan.get("rallyPoints") or {}).get("points") if isinstance(plan, dict) else None
    if rally:
        notes.append(f"rallyPoints: {len(rally)} point(s) ignored")
    return PlanImport(mission, origin, notes)


def _lat_lon(point: Any) -> tuple[float, float] | None:
    """A [lat, lon] pair of finite numbers, or None."""
    if not isinstance(point, list | tuple) or len(point) != 2:
        return None
    lat, lon = num(point[0]), num(point[1])
    return None if lat is None or lon is None else (lat, lon)


def _import_geofence(
    fence: Any, origin: GeodeticOrigin, notes: list[str], problems: list[Problem]
) -> dict[str, Any] | None:
    """Our geofence from a QGC geoFence: an inclusion circle around home gives
    max_horizontal_m, the first inclusion polygon gives the polygon (local [n, e] corners).
    QGC fences carry no altitude band: max_altitude_m is FENCE_MAX_ALTITUDE_M (noted).
    A corner or centre that is not a [lat, lon] pair in range is a problem."""
    if not isinstance(fence, dict):
        return None
    polygon: list[list[float]] | None = None
    radius_m: float | None = None
    for j, poly in enumerate(fence.get("polygons") or []):
        pts = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(pts, list) or len(pts) < 3:
            notes.append(f"geoFence.polygons[{j}]: fewer than 3 points, ignored")
            continue
        if not poly.get("inclusion", True) or polygon is not None:
            notes.append(f"geoFence.polygons[{j}]: only one inclusion polygon is used, ignored")
            continue
        polygon = []
        for k, point in enumerate(pts):
            loc = f"geoFence.polygons[{j}].polygon[{k}]"
            pair = _lat_lon(point)
            if pair is None:
                problems.append(Problem(loc, "must be [latitude, longitude]"))
                continue
            p = _to_ned(origin, loc, pair[0], pair[1], origin.alt_m, problems)
            if p is not None:
                polygon.append([p[0], p[1]])
    for j, item in enumerate(fence.get("circles") or []):
        circle = item.get("circle") if isinstance(item, dict) else None
        center = circle.get("center") if isinstance(circle, dict) else None
        radius = num(circle.get("radius")) if isinstance(circle, dict) else None
        pair = _lat_lon(center)
        if not (pair is not None and radius and radius > 0):
            notes.append(f"geoFence.circles[{j}]: not a circle with a centre and radius, ignored")
            continue
        p = _to_ned(origin, f"geoFence.circles[{j}].circle.center", pair[0], pair[1],
                    origin.alt_m, problems)
        if p is None:
            continue
        n, e = p[0], p[1]
        if not item.get("inclusion", True) or math.hypot(n, e) > 1.0 or radius_m is not None:
            notes.append(
                f"geoFence.circles[{j}]: only one inclusion circle around home is used, ignored"
            )
            continue
        radius_m = radius
    if polygon is None and radius_m is None:
        return None
    if radius_m is None:
        radius_m = max(math.hypot(n, e) for n, e in polygon or [[0.0, 0.0]]) + 1.0
    notes.append(
        f"geoFence: .plan fences have no altitude band; max_altitude_m set to "
        f"{FENCE_MAX_ALTITUDE_M:g} m"
    )
    out: dict[str, Any] = {
        "max_horizontal_m": radius_m,
        "max_altitude_m": FENCE_MAX_ALTITUDE_M,
        "min_altitude_m": 0.0,
    }
    if polygon is not None:
        out["polygon"] = polygon
    return out


@dataclass(frozen=True)
class ImportedPlan:
    """A .plan imported and validated: the Mission, its canonical file dict (what the web
    API returns and stores, what ``gcs mission import`` writes), the origin used (home,
    local (0, 0, 0)) and what was not carried over."""

    mission: Mission
    canonical: dict[str, Any]
    origin: GeodeticOrigin
    notes: list[str]

    def origin_dict(self) -> dict[str, float]:
        """The origin as {"lat_deg", "lon_deg", "alt_m"} (degrees, metres AMSL)."""
        o = self.origin
        return {"lat_deg": o.lat_deg, "lon_deg": o.lon_deg, "alt_m": o.alt_m}


def import_plan(
    plan: Any, *, name: str | None = None, use_plan_speeds: bool = False
) -> ImportedPlan:
    """:func:`plan_to_mission`, then the mission validation of :mod:`gcs.mission.io`.

    Raises PlanFormatError when the document cannot be converted, MissionError when the
    converted mission is not valid (e.g. plan speeds above the speed limit); both list every
    problem with its location.
    """
    imported = plan_to_mission(plan, name=name, use_plan_speeds=use_plan_speeds)
    mission = mission_from_dict(imported.mission)
    return ImportedPlan(mission, mission_to_dict(mission), imported.origin, imported.notes)


def plan_from_json(text: str) -> Any:
    """Parse .plan JSON text; a syntax error is a PlanFormatError at "line L column C"."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFormatError([Problem(f"line {exc.lineno} column {exc.colno}",
                                       f"not valid JSON: {exc.msg}")]) from None
