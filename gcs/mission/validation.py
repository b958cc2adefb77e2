"""Whole-mission checks and the error type that lists every problem with its location.

Locations are paths into the mission file, e.g. ``segments[3].radius``; messages say what
is wrong and, for numbers, by how much (``segments[1].start: 0.35 m away from the end of
segments[0] ...``). Per-field checks (finite numbers, radius > 0, durations >= 0, zero-length
lines) live in :mod:`gcs.mission.model`; this module checks what needs the whole mission:
gaps between consecutive segments, speed limits and the geofence (sampled on the compiled
geometry). It is the one place these checks run: :func:`gcs.mission.io.mission_from_dict`
calls :func:`check_mission`, and :data:`CheckedMission` is the pydantic type (model + these
checks with the default limits) for request bodies and ``TypeAdapter`` use.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import AfterValidator

from gcs.mission.geometry import compile_segment
from gcs.mission.model import Defaults, Mission
from gcs.mission.segment_bounds import (
    altitude_extremes,
    farthest_horizontal,
    first_outside_polygon,
    piece_of,
)


@dataclass(frozen=True, slots=True)
class Problem:
    """One thing wrong with a mission: ``location`` (path into the file) and ``message``."""

    location: str
    message: str

    def __str__(self) -> str:
        return f"{self.location}: {self.message}" if self.location else self.message

    def to_dict(self) -> dict[str, str]:
        """JSON form: {"location": ..., "message": ...}."""
        return {"location": self.location, "message": self.message}


class ProblemsError(Exception):
    """A file that cannot be used; ``problems`` lists every problem with its location.

    Subclasses name what was read in ``subject`` ("mission", "scenario", ...).
    """

    subject = "input"

    def __init__(self, problems: Iterable[Problem], source: str | None = None):
        self.problems: list[Problem] = list(problems)
        self.source = source
        super().__init__(str(self))

    def __str__(self) -> str:
        head = f"{self.source}: " if self.source else ""
        n = len(self.problems)
        lines = [f"{head}{n} problem{'s' if n != 1 else ''} in {self.subject}"]
        lines += [f"  {p}" for p in self.problems]
        return "\n".join(lines)


class MissionError(ProblemsError):
    """A mission that cannot be used; ``problems`` lists every problem found."""

    subject = "mission"


@dataclass(frozen=True, slots=True)
class ValidationLimits:
    """Configurable limits for :func:`check_mission`.

    max_speed_m_s: largest allowed eta_trav (also |speed| in the speed schedule) [m/s];
    max_convergence_speed_m_s: largest allowed eta_conv [m/s]; gap_tolerance_m: how far the
    end of one segment may be from the start of the next [m]. (The geofence check is closed
    form per segment and needs no sampling step.)
    """

    max_speed_m_s: float = 3.0
    max_convergence_speed_m_s: float = 3.0
    gap_tolerance_m: float = 0.05

    def __post_init__(self) -> None:
        for name in ("max_speed_m_s", "max_convergence_speed_m_s", "gap_tolerance_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ValidationLimits.{name} must be a finite number > 0")


DEFAULT_LIMITS = ValidationLimits()


def _fmt(p: Iterable[float]) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in p) + "]"


def start_location(index: int, kind: str) -> str:
    """Where a segment's start point is set in the file (a circle's start is derived from
    its bearing)."""
    field = {"line": ".start", "hover": ".position", "circle": ".start_bearing_deg"}[kind]
    return f"segments[{index}]{field}"


def gap_problems(segments: Sequence[Any], limits: ValidationLimits = DEFAULT_LIMITS
                 ) -> list[Problem]:
    """Consecutive segments must meet: end of segments[i-1] == start of segments[i].

    ``segments`` are segment models; ``None`` entries (invalid segments) are skipped."""
    problems = []
    for i in range(1, len(segments)):
        prev, cur = segments[i - 1], segments[i]
        if prev is None or cur is None:
            continue
        prev_end = prev.end_point()
        start = cur.start_point()
        gap = math.dist(prev_end, start)
        if gap > limits.gap_tolerance_m:
            problems.append(Problem(
                start_location(i, cur.type),
                f"starts at {_fmt(start)}, {gap:.3f} m away from the end of segments[{i - 1}] "
                f"at {_fmt(prev_end)} (tolerance {limits.gap_tolerance_m} m)",
            ))
    return problems


def check_gaps(mission: Mission, limits: ValidationLimits = DEFAULT_LIMITS) -> list[Problem]:
    """Gaps between consecutive segments of a mission (see :func:`gap_problems`)."""
    return gap_problems(mission.segments, limits)


def speed_problems(defaults: Any, segments: Sequence[Any], schedule: Sequence[Any],
                   limits: ValidationLimits = DEFAULT_LIMITS) -> list[Problem]:
    """eta_trav and eta_conv within the limits (defaults, per segment, speed schedule).

    Any part may be ``None`` (skipped), so partially valid missions can still be checked."""
    problems = []

    def over(loc: str, value: float | None, limit: float) -> None:
        if value is not None and abs(value) > limit:
            problems.append(Problem(loc, f"{value} m/s is above the limit of {limit} m/s"))

    if defaults is not None:
        over("defaults.speed", defaults.speed, limits.max_speed_m_s)
        over("defaults.convergence_speed", defaults.convergence_speed,
             limits.max_convergence_speed_m_s)
    for i, seg in enumerate(segments):
        if seg is not None:
            over(f"segments[{i}].speed", seg.speed, limits.max_speed_m_s)
            over(f"segments[{i}].convergence_speed", seg.convergence_speed,
                 limits.max_convergence_speed_m_s)
    for i, change in enumerate(schedule):
        if change is not None:
            over(f"speed_schedule[{i}].speed", change.speed, limits.max_speed_m_s)
    return problems


def check_speeds(mission: Mission, limits: ValidationLimits = DEFAULT_LIMITS) -> list[Problem]:
    """Speed limits of a mission (see :func:`speed_problems`)."""
    return speed_problems(mission.defaults, mission.segments, mission.speed_schedule, limits)


def geofence_problems(fence: Any, segments: Sequence[Any],
                      limits: ValidationLimits = DEFAULT_LIMITS) -> list[Problem]:
    """Every segment stays inside ``fence``, checked in closed form per segment
    (:mod:`gcs.mission.segment_bounds`: the farthest point from home, the lowest and highest
    point, the first point outside the polygon; cost independent of the segment's length).
    ``None`` segments are skipped."""
    if fence is None:
        return []
    problems = []
    for i, seg in enumerate(segments):
        if seg is None:
            continue
        piece = piece_of(compile_segment(seg, Defaults(), i))
        found: list[str] = []
        horiz, p = farthest_horizontal(piece, (0.0, 0.0))
        if horiz > fence.max_horizontal_m:
            found.append(f"leaves the geofence at {_fmt(p)}: {horiz:.2f} m from home "
                         f"(max_horizontal_m {fence.max_horizontal_m})")
        (low, p_low), (high, p_high) = altitude_extremes(piece)
        if high > fence.max_altitude_m:
            found.append(f"leaves the geofence at {_fmt(p_high)}: altitude {high:.2f} m "
                         f"(max_altitude_m {fence.max_altitude_m})")
        if low < fence.min_altitude_m:
            found.append(f"leaves the geofence at {_fmt(p_low)}: altitude {low:.2f} m "
                         f"(min_altitude_m {fence.min_altitude_m})")
        if fence.polygon is not None:
            out = first_outside_polygon(piece, fence.polygon)
            if out is not None:
                found.append(f"leaves the geofence polygon at {_fmt(out)}")
        problems += [Problem(f"segments[{i}]", msg) for msg in found]
    return problems


def check_geofence(mission: Mission, limits: ValidationLimits = DEFAULT_LIMITS) -> list[Problem]:
    """Geofence of a mission (see :func:`geofence_problems`)."""
    return geofence_problems(mission.geofence, mission.segments, limits)


def check_mission(mission: Mission, limits: ValidationLimits = DEFAULT_LIMITS) -> list[Problem]:
    """Every whole-mission problem (gaps, speed limits, geofence); empty when fine."""
    return check_gaps(mission, limits) + check_speeds(mission, limits) + check_geofence(
        mission, limits)


def _passes_checks(mission: Mission) -> Mission:
    problems = check_mission(mission, DEFAULT_LIMITS)
    if problems:
        raise ValueError("; ".join(str(p) for p in problems))
    return mission


CheckedMission = Annotated[Mission, AfterValidator(_passes_checks)]
"""A Mission that also passed :func:`check_mission` with DEFAULT_LIMITS, as a pydantic type:
``TypeAdapter(CheckedMission).validate_python(data)`` raises a ValidationError naming each
problem (use :func:`gcs.mission.io.mission_from_dict` for a list of located problems)."""
