"""Hard limits on a mission document, checked on the raw parsed JSON before anything else.

These run before the pydantic model, the geometry and the geofence (so nothing expensive
ever sees an oversized mission) and make the input strict: a number must be a JSON number
(not a string such as ``"1.0"``, not ``true``), finite, and within its bound. Every problem
has a location (``segments[3].radius``) like the model's own.

The limits (documented in docs/security.md):

==========================  =================================================
MAX_NAME_CHARS              200 characters in ``name``
MAX_SEGMENTS                500 segments
MAX_LIST_ITEMS              256 obstacles, speed changes, polygon vertices
MAX_COORDINATE_M            10 km: any point, radius or fence size [m]
MAX_TURNS                   100 turns (``arc_deg`` at most 36,000 deg)
MAX_PATH_LENGTH_M           20 km of path in total (lines + arcs)
MAX_MAGNITUDE               1e6 for any other number (durations, times, gains)
MIN_LENGTH_M                1 mm: smallest radius or height
==========================  =================================================
"""

from __future__ import annotations

import math
from typing import Any

from gcs.mission.validation import Problem

MAX_NAME_CHARS = 200
MAX_SEGMENTS = 500
MAX_LIST_ITEMS = 256
MAX_COORDINATE_M = 10_000.0
MAX_TURNS = 100.0
MAX_PATH_LENGTH_M = 20_000.0
MAX_MAGNITUDE = 1e6
MIN_LENGTH_M = 1e-3

VECTOR_KEYS = {"start", "end", "center", "position", "min", "max", "normal"}
LENGTH_KEYS = {"radius", "max_horizontal_m", "max_altitude_m", "min_altitude_m", "height"}
NUMBER_KEYS = LENGTH_KEYS | {
    "speed", "convergence_speed", "k_f", "start_bearing_deg", "turns", "arc_deg",
    "duration_s", "t_s", "ramp_s", "lat_deg", "lon_deg", "alt_m",
}
LIST_KEYS = {"obstacles": MAX_LIST_ITEMS, "speed_schedule": MAX_LIST_ITEMS,
             "segments": MAX_SEGMENTS}


def is_number(v: Any) -> bool:
    """A JSON number: int or float, not bool."""
    return isinstance(v, int | float) and not isinstance(v, bool)


def number_problem(loc: str, v: Any, bound: float) -> Problem | None:
    """Why ``v`` is not a finite number with |v| <= bound (None when it is)."""
    if v is None:
        return None
    if not is_number(v):
        return Problem(loc, f"must be a JSON number, got {type(v).__name__} "
                            f"(strings and booleans are not converted)")
    if not math.isfinite(v):
        return Problem(loc, f"must be a finite number (got {v})")
    if abs(v) > bound:
        return Problem(loc, f"magnitude {abs(v):.6g} is over the limit {bound:g}")
    return None


def _vector(loc: str, v: Any, out: list[Problem]) -> None:
    if not isinstance(v, list):
        return  # the model reports the shape
    for k, x in enumerate(v[:4]):
        p = number_problem(f"{loc}[{k}]", x, MAX_COORDINATE_M)
        if p:
            out.append(p)


def _object(loc: str, obj: dict[str, Any], out: list[Problem]) -> None:
    for key, v in obj.items():
        where = f"{loc}.{key}" if loc else str(key)
        if key == "type" and not isinstance(v, str):
            out.append(Problem(where, f"must be a string, got {type(v).__name__}"))
        elif key in VECTOR_KEYS:
            before = len(out)
            _vector(where, v, out)
            # Length only of a normal whose components passed (hypot: no overflow).
            if (key == "normal" and len(out) == before and isinstance(v, list)
                    and all(map(is_number, v))
                    and 0.0 < math.hypot(*(float(x) for x in v)) < 1e-3):
                out.append(Problem(where, "must be a vector of length >= 1e-3"))
        elif key in NUMBER_KEYS:
            bound = MAX_COORDINATE_M if key in LENGTH_KEYS else MAX_MAGNITUDE
            if key == "turns":
                bound = MAX_TURNS
            elif key == "arc_deg":
                bound = 360.0 * MAX_TURNS
            p = number_problem(where, v, bound)
            if p:
                out.append(p)
            elif key in ("radius", "height") and is_number(v) and 0 < abs(v) < MIN_LENGTH_M:
                out.append(Problem(where, f"{v:g} m is below the resolution {MIN_LENGTH_M} m"))


def _path_length(segments: list[Any]) -> float:
    """Length of the well-formed lines and circles [m] (others are the model's business)."""
    total = 0.0
    for seg in segments:
        if not isinstance(seg, dict):
            continue
        try:
            if seg.get("type") == "line":
                total += math.dist(seg["start"], seg["end"])
            elif seg.get("type") == "circle":
                r = float(seg["radius"])
                arc = seg.get("arc_deg")
                sweep = (math.radians(arc) if is_number(arc)
                         else 2 * math.pi * (seg["turns"] if is_number(seg.get("turns")) else 1))
                total += abs(r * sweep)
        except (KeyError, TypeError, ValueError):
            continue
    return total


def input_limit_problems(data: Any) -> list[Problem]:
    """Every limit or strict-type problem of a raw mission document (empty: within limits).
    Cheap: one pass over the document, no geometry."""
    if not isinstance(data, dict):
        return []
    out: list[Problem] = []
    name = data.get("name")
    if isinstance(name, str) and len(name) > MAX_NAME_CHARS:
        out.append(Problem("name", f"{len(name)} characters; at most {MAX_NAME_CHARS}"))
    for key, most in LIST_KEYS.items():
        items = data.get(key)
        if isinstance(items, list) and len(items) > most:
            out.append(Problem(key, f"{len(items)} items; at most {most}"))
    if out:
        return out  # nothing is looked at item by item when a list is too long
    for key in ("defaults", "geofence", "home"):
        if isinstance(data.get(key), dict):
            _object(key, data[key], out)
    for key in ("segments", "obstacles", "speed_schedule"):
        items = data.get(key)
        if isinstance(items, list):
            for i, item in enumerate(items):
                if isinstance(item, dict):
                    _object(f"{key}[{i}]", item, out)
    fence = data.get("geofence")
    polygon = fence.get("polygon") if isinstance(fence, dict) else None
    if isinstance(polygon, list):
        if len(polygon) > MAX_LIST_ITEMS:
            out.append(Problem("geofence.polygon",
                               f"{len(polygon)} vertices; at most {MAX_LIST_ITEMS}"))
        else:
            for i, v in enumerate(polygon):
                _vector(f"geofence.polygon[{i}]", v, out)
    segments = data.get("segments")
    if not out and isinstance(segments, list):
        length = _path_length(segments)
        if length > MAX_PATH_LENGTH_M:
            out.append(Problem("segments", f"path is {length:.0f} m long; at most "
                                           f"{MAX_PATH_LENGTH_M:.0f} m"))
    return out
