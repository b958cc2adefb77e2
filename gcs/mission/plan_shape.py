"""The shape a .plan document must have before it is converted, with located problems.

QGroundControl files are JSON written by a program, but an upload can be anything: this
pass checks, without converting anything, that every container the importer walks is the
container it expects (objects, lists, [lat, lon] pairs of JSON numbers, no strings or
booleans for numbers) and that the lists are bounded (MAX_PLAN_ITEMS items, MAX_FENCE_POINTS
fence corners, circles or rally points). Pure: no I/O.
"""

from __future__ import annotations

from typing import Any

from gcs.mission.input_limits import MAX_LIST_ITEMS, MAX_SEGMENTS, is_number
from gcs.mission.validation import Problem

MAX_PLAN_ITEMS = 2 * MAX_SEGMENTS
MAX_FENCE_POINTS = MAX_LIST_ITEMS


def _kind(v: Any) -> str:
    return "null" if v is None else type(v).__name__


def _list(loc: str, v: Any, most: int, out: list[Problem], optional: bool = True) -> list:
    if v is None and optional:
        return []
    if not isinstance(v, list):
        out.append(Problem(loc, f"must be a list, got {_kind(v)}"))
        return []
    if len(v) > most:
        out.append(Problem(loc, f"{len(v)} entries; at most {most}"))
        return []
    return v


def _pair(loc: str, v: Any, out: list[Problem]) -> None:
    if not (isinstance(v, list) and len(v) == 2 and all(is_number(x) for x in v)):
        out.append(Problem(loc, "must be [latitude, longitude] as two JSON numbers"))


def plan_shape_problems(plan: dict[str, Any]) -> list[Problem]:
    """Every shape problem of a parsed .plan object (empty: the importer may walk it)."""
    out: list[Problem] = []
    mission = plan.get("mission")
    if isinstance(mission, dict):
        items = _list("mission.items", mission.get("items"), MAX_PLAN_ITEMS, out, False)
        for i, item in enumerate(items):
            loc = f"mission.items[{i}]"
            if not isinstance(item, dict):
                continue  # the importer names it
            params = item.get("params")
            if params is not None and not isinstance(params, list):
                out.append(Problem(f"{loc}.params", f"must be a list, got {_kind(params)}"))
            for key in ("frame", "command"):
                v = item.get(key)
                if v is not None and not is_number(v):
                    out.append(Problem(f"{loc}.{key}", f"must be a number, got {_kind(v)}"))
            for key in ("type", "complexItemType"):
                v = item.get(key)
                if v is not None and not isinstance(v, str):
                    out.append(Problem(f"{loc}.{key}", f"must be a string, got {_kind(v)}"))
        home = mission.get("plannedHomePosition")
        if isinstance(home, list):
            for k, v in enumerate(home):
                if v is not None and not is_number(v):
                    out.append(Problem(f"mission.plannedHomePosition[{k}]",
                                       f"must be a number, got {_kind(v)}"))
    fence = plan.get("geoFence")
    if fence is not None and not isinstance(fence, dict):
        out.append(Problem("geoFence", f"must be an object, got {_kind(fence)}"))
    elif isinstance(fence, dict):
        polygons = _list("geoFence.polygons", fence.get("polygons"), MAX_FENCE_POINTS, out)
        for j, poly in enumerate(polygons):
            loc = f"geoFence.polygons[{j}]"
            if not isinstance(poly, dict):
                out.append(Problem(loc, f"must be an object, got {_kind(poly)}"))
                continue
            pts = _list(f"{loc}.polygon", poly.get("polygon"), MAX_FENCE_POINTS, out)
            for k, p in enumerate(pts):
                _pair(f"{loc}.polygon[{k}]", p, out)
        circles = _list("geoFence.circles", fence.get("circles"), MAX_FENCE_POINTS, out)
        for j, item in enumerate(circles):
            loc = f"geoFence.circles[{j}]"
            circle = item.get("circle") if isinstance(item, dict) else None
            if not isinstance(circle, dict):
                out.append(Problem(f"{loc}.circle", "must be an object with center and radius"))
                continue
            _pair(f"{loc}.circle.center", circle.get("center"), out)
            if not is_number(circle.get("radius")):
                out.append(Problem(f"{loc}.circle.radius", "must be a JSON number"))
    rally = plan.get("rallyPoints")
    if rally is not None and not isinstance(rally, dict):
        out.append(Problem("rallyPoints", f"must be an object, got {_kind(rally)}"))
    elif isinstance(rally, dict):
        _list("rallyPoints.points", rally.get("points"), MAX_FENCE_POINTS, out)
    return out
