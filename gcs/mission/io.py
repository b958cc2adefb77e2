"""Loading and saving mission files, reporting every problem with its location.

``load_mission`` / ``mission_from_dict`` raise :class:`MissionError` whose ``problems`` list
every problem found (per-field errors from the pydantic models, then the whole-mission
checks: gaps, speed limits, geofence), each with a location such as ``segments[3].radius``.
``save_mission`` writes atomically (:mod:`common.atomic_write`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from common.atomic_write import atomic_write_text
from gcs.mission.geometry import compile_path
from gcs.mission.input_limits import input_limit_problems
from gcs.mission.model import (
    OBSTACLE_TYPES,
    SCHEMA_ID,
    SEGMENT_TYPES,
    Defaults,
    Geofence,
    Mission,
    Segment,
    SpeedChange,
)
from gcs.mission.validation import (
    DEFAULT_LIMITS,
    MissionError,
    Problem,
    ValidationLimits,
    check_mission,
    gap_problems,
    geofence_problems,
    speed_problems,
)

__all__ = ["MissionError", "Problem", "ValidationLimits", "load_mission", "mission_from_dict",
           "mission_from_json", "mission_summary", "mission_to_dict",
           "problems_from_validation_error",
           "save_mission"]

_SEGMENT_ADAPTER: TypeAdapter = TypeAdapter(Segment)
_CHANGE_ADAPTER: TypeAdapter = TypeAdapter(SpeedChange)
_TAGS = set(SEGMENT_TYPES) | set(OBSTACLE_TYPES)


def _location(loc: tuple[Any, ...]) -> str:
    out = ""
    prev_was_index = False
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            prev_was_index = True
            continue
        if prev_was_index and part in _TAGS:
            # pydantic puts the discriminated-union tag in the path; the file has no such key
            prev_was_index = False
            continue
        out += f".{part}" if out else str(part)
        prev_was_index = False
    return out


def _message(err: dict[str, Any]) -> str:
    kind = err.get("type", "")
    msg = str(err.get("msg", ""))
    ctx = err.get("ctx") or {}
    if kind == "missing":
        return "required field is missing"
    if kind == "union_tag_invalid":
        return (f"unknown type {ctx.get('tag')!r} (expected one of "
                f"{ctx.get('expected_tags')})")
    if kind == "union_tag_not_found":
        return "needs a \"type\" key"
    if kind == "extra_forbidden":
        return "unknown key (check the spelling; see the mission schema)"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if msg.startswith("Input should be "):
        msg = "must be " + msg[len("Input should be "):]
    if "input" in err and kind not in ("missing",) and not isinstance(err["input"], dict | list):
        got = err["input"]
        if "(got" not in msg:
            msg += f" (got {got!r})"
    return msg


def problems_from_validation_error(exc: ValidationError, prefix: str = "") -> list[Problem]:
    """Pydantic errors as :class:`Problem` s with file-style locations."""
    problems = []
    for err in exc.errors():
        loc = _location(tuple(err.get("loc", ())))
        if prefix:
            loc = f"{prefix}{'.' if loc and not loc.startswith('[') else ''}{loc}"
        problems.append(Problem(loc, _message(err)))
    return problems


def _validated_parts(data: dict[str, Any], key: str, adapter: TypeAdapter) -> list[Any]:
    raw = data.get(key)
    if not isinstance(raw, list):
        return []
    parts = []
    for item in raw:
        try:
            parts.append(adapter.validate_python(item))
        except ValidationError:
            parts.append(None)
    return parts


def _validated_part(data: dict[str, Any], key: str, model: Any) -> Any:
    if key not in data:
        return model() if model is Defaults else None
    try:
        return model.model_validate(data[key])
    except ValidationError:
        return None


_SHAPE_KEYS = {
    "line": ("type", "start", "end"),
    "circle": ("type", "center", "radius", "start_bearing_deg", "turns", "arc_deg",
               "direction", "normal"),
    "hover": ("type", "position"),
}


def _segment_shape(raw: Any) -> Any:
    """Just the geometry of a raw segment (None if even that is invalid): the gap between
    two segments can be checked even when, say, a hover's duration is wrong."""
    if not isinstance(raw, dict) or raw.get("type") not in _SHAPE_KEYS:
        return None
    shape = {k: raw[k] for k in _SHAPE_KEYS[raw["type"]] if k in raw}
    if raw["type"] == "hover":
        shape["duration_s"] = 0.0
    try:
        return _SEGMENT_ADAPTER.validate_python(shape)
    except ValidationError:
        return None


def _partial_checks(data: dict[str, Any], limits: ValidationLimits) -> list[Problem]:
    """Whole-mission checks over the parts that are valid on their own (used when the
    mission failed field validation, so gaps and limits are still reported)."""
    segments = _validated_parts(data, "segments", _SEGMENT_ADAPTER)
    raw_segments = data.get("segments")
    shapes = ([_segment_shape(raw) for raw in raw_segments]
              if isinstance(raw_segments, list) else [])
    schedule = _validated_parts(data, "speed_schedule", _CHANGE_ADAPTER)
    defaults = _validated_part(data, "defaults", Defaults)
    fence = _validated_part(data, "geofence", Geofence)
    return (gap_problems(shapes, limits)
            + speed_problems(defaults, segments, schedule, limits)
            + geofence_problems(fence, segments, limits))


def mission_from_dict(data: Any, limits: ValidationLimits | None = None) -> Mission:
    """Validate a parsed mission file; raises :class:`MissionError` listing every problem."""
    limits = limits or DEFAULT_LIMITS
    if not isinstance(data, dict):
        raise MissionError([Problem("", f"a mission must be a JSON object, got "
                                        f"{type(data).__name__}")])
    over = input_limit_problems(data)  # strict types and hard limits before any geometry
    if over:
        raise MissionError(over)
    problems: list[Problem] = []
    if "schema" not in data:
        problems.append(Problem("schema", f"required field is missing (expected {SCHEMA_ID!r})"))
    try:
        mission = Mission.model_validate(data)
    except ValidationError as exc:
        problems += problems_from_validation_error(exc)
        problems += _partial_checks(data, limits)
        raise MissionError(problems) from None
    problems += check_mission(mission, limits)
    if problems:
        raise MissionError(problems)
    return mission


def mission_from_json(text: str, limits: ValidationLimits | None = None) -> Mission:
    """Parse and validate mission JSON text; raises :class:`MissionError`."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionError([Problem(f"line {exc.lineno} column {exc.colno}",
                                    f"not valid JSON: {exc.msg}")]) from None
    return mission_from_dict(data, limits)


def load_mission(path: str | os.PathLike[str], limits: ValidationLimits | None = None
                 ) -> Mission:
    """Read and validate a mission file; raises :class:`MissionError` (with ``source``)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionError([Problem("", f"cannot read the file: {exc.strerror or exc}")],
                           source=str(path)) from None
    except UnicodeDecodeError as exc:
        raise MissionError([Problem("", f"not UTF-8 text: {exc.reason}")],
                           source=str(path)) from None
    try:
        return mission_from_json(text, limits)
    except MissionError as exc:
        raise MissionError(exc.problems, source=str(path)) from None


def mission_to_dict(mission: Mission) -> dict[str, Any]:
    """The file form of a mission (JSON-ready; unset optional keys left out)."""
    return mission.model_dump(mode="json", by_alias=True, exclude_none=True)


def save_mission(path: str | os.PathLike[str], mission: Mission) -> None:
    """Write a mission file atomically (a reader never sees a half-written file)."""
    text = json.dumps(mission_to_dict(mission), indent=2, allow_nan=False) + "\n"
    atomic_write_text(path, text)


def mission_summary(mission: Mission) -> dict[str, Any]:
    """Headline figures of a valid mission: name, segment count and kinds, path length [m],
    nominal time (length / speed + hovers, no ramps) [s], obstacles, finish."""
    path = compile_path(mission)
    return {
        "name": mission.name,
        "segments": len(mission.segments),
        "kinds": [s.type for s in mission.segments],
        "length_m": round(path.length_m, 6),
        "nominal_time_s": round(path.nominal_time_s, 6),
        "obstacles": len(mission.obstacles),
        "geofence": mission.geofence is not None,
        "speed_changes": len(mission.speed_schedule),
        "finish": mission.finish,
    }
