"""Mission file model (schema ``streamline.mission/1``): segments, defaults, obstacles, fence.

Frames and units: every point is ``[north, east, down]`` in metres, local NED relative to
home; speeds in m/s; ``k_f`` in 1/m; durations in seconds; angles in degrees (file edge only).

Segments (``"type"`` is the discriminator):

* ``line``: ``start`` -> ``end``.
* ``circle``: ``center``, ``radius``; starts at ``start_bearing_deg`` (0 = north of the
  centre, 90 = east) and sweeps ``turns`` (fractions allowed; or ``arc_deg`` instead, not
  both; default one turn) in ``direction`` ``"cw"`` or ``"ccw"`` *as seen from above*
  (cw = north -> east -> south). ``normal`` tilts the circle's plane: the circle lies in the
  plane through ``center`` perpendicular to ``normal`` (default ``[0, 0, -1]``, i.e. up, a
  horizontal circle), and cw/ccw is as seen from the side ``normal`` points to. The bearing
  reference (0 deg) is north projected onto that plane (east, if ``normal`` is along north);
  bearing 90 deg is that reference turned a quarter turn clockwise.
* ``hover``: hold ``position`` for ``duration_s``; a hover never travels (``speed`` must be
  0 or absent).

Each segment may override ``speed`` (eta_trav), ``convergence_speed`` (eta_conv) and ``k_f``;
``None`` means "use the mission ``defaults``" (thesis: 0.2 m/s, 0.2 m/s, 8.0).

Obstacles are for simulation only: a ``cylinder`` stands on the ground at ``center`` [n, e]
up to ``height`` metres (down = -height); a ``box`` spans ``min`` .. ``max`` [n, e, d].

The models only describe: plain pydantic v2 models with per-field checks.
``Mission.model_json_schema()`` gives the JSON schema and validating a bad body gives pydantic
errors with locations. The whole-mission checks (gaps between segments, speed limits,
geofence) need the geometry and live in one place, :mod:`gcs.mission.validation`:
:func:`gcs.mission.io.mission_from_dict` runs both and reports every problem with its
location, and ``gcs.mission.validation.CheckedMission`` is the pydantic type that runs both
(for a request body or a TypeAdapter). This module imports nothing else of ``gcs.mission``.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

SCHEMA_ID = "streamline.mission/1"



def _finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"must be a finite number (got {value})")
    return value


def _positive(value: float) -> float:
    if not value > 0.0:
        raise ValueError(f"must be > 0 (got {value})")
    return value


def _non_negative(value: float) -> float:
    if not value >= 0.0:
        raise ValueError(f"must be >= 0 (got {value})")
    return value


Finite = Annotated[float, AfterValidator(_finite)]
Positive = Annotated[float, AfterValidator(_finite), AfterValidator(_positive)]
NonNegative = Annotated[float, AfterValidator(_finite), AfterValidator(_non_negative)]
Vec3 = tuple[Finite, Finite, Finite]
Vec2 = tuple[Finite, Finite]

DEFAULT_NORMAL_NED: tuple[float, float, float] = (0.0, 0.0, -1.0)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class _Overrides(_Strict):
    speed: NonNegative | None = None
    convergence_speed: Positive | None = None
    k_f: Positive | None = None


class Line(_Overrides):
    """Straight segment from ``start`` to ``end`` [m, NED]."""

    type: Literal["line"] = "line"
    start: Vec3
    end: Vec3

    @field_validator("end")
    @classmethod
    def _not_zero_length(cls, end: tuple[float, float, float], info: ValidationInfo):
        start = info.data.get("start")
        if start is not None and math.dist(start, end) < 1e-6:
            raise ValueError("zero-length line: end is the same point as start")
        return end

    @field_validator("speed")
    @classmethod
    def _travels(cls, speed: float | None) -> float | None:
        if speed is not None and speed <= 0.0:
            raise ValueError(
                f"must be > 0 (got {speed}); a line with speed 0 never ends, use a hover"
            )
        return speed

    def start_point(self) -> tuple[float, float, float]:
        """Where the segment starts [m, NED]."""
        return tuple(map(float, self.start))  # type: ignore[return-value]

    def end_point(self) -> tuple[float, float, float]:
        """Where the segment ends [m, NED]."""
        return tuple(map(float, self.end))  # type: ignore[return-value]


class Circle(_Overrides):
    """Circle or arc; see the module docstring for the bearing and direction convention."""

    type: Literal["circle"] = "circle"
    center: Vec3
    radius: Positive
    start_bearing_deg: Finite = 0.0
    turns: Positive | None = None
    arc_deg: Positive | None = None
    direction: Literal["cw", "ccw"] = "cw"
    normal: Vec3 | None = None

    @field_validator("normal")
    @classmethod
    def _normal_nonzero(cls, normal: tuple[float, float, float] | None):
        if normal is not None and math.hypot(*normal) < 1e-9:
            raise ValueError("must be a non-zero vector")
        return normal

    @field_validator("speed")
    @classmethod
    def _travels(cls, speed: float | None) -> float | None:
        if speed is not None and speed <= 0.0:
            raise ValueError(
                f"must be > 0 (got {speed}); a circle with speed 0 never ends, use a hover"
            )
        return speed

    @model_validator(mode="after")
    def _one_sweep(self) -> Circle:
        if self.turns is not None and self.arc_deg is not None:
            raise ValueError("give either turns or arc_deg, not both")
        return self

    @property
    def sweep_rad(self) -> float:
        """Total swept angle [rad] (default one turn)."""
        if self.arc_deg is not None:
            return math.radians(self.arc_deg)
        return 2.0 * math.pi * (self.turns if self.turns is not None else 1.0)

    @property
    def normal_ned(self) -> tuple[float, float, float]:
        """Unit plane normal [NED] (default up)."""
        n = self.normal if self.normal is not None else DEFAULT_NORMAL_NED
        norm = math.hypot(*n)
        return (n[0] / norm, n[1] / norm, n[2] / norm)

    def basis(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """In-plane unit vectors (bearing 0 deg, bearing 90 deg) [NED]."""
        n = self.normal_ned
        ref = (1.0, 0.0, 0.0)
        if abs(n[0]) > 1.0 - 1e-9:
            ref = (0.0, 1.0, 0.0)
        dot = ref[0] * n[0] + ref[1] * n[1] + ref[2] * n[2]
        u = (ref[0] - dot * n[0], ref[1] - dot * n[1], ref[2] - dot * n[2])
        norm = math.hypot(*u)
        u = (u[0] / norm, u[1] / norm, u[2] / norm)
        # w = u x n: a quarter turn clockwise as seen from the tip of n.
        w = (u[1] * n[2] - u[2] * n[1], u[2] * n[0] - u[0] * n[2], u[0] * n[1] - u[1] * n[0])
        return u, w

    def point_at_sweep(self, sweep_rad: float) -> tuple[float, float, float]:
        """The point reached after sweeping ``sweep_rad`` from the start [m, NED]."""
        sign = 1.0 if self.direction == "cw" else -1.0
        bearing = math.radians(self.start_bearing_deg) + sign * sweep_rad
        u, w = self.basis()
        c, s = math.cos(bearing), math.sin(bearing)
        r = float(self.radius)
        return tuple(  # type: ignore[return-value]
            float(self.center[k]) + r * (c * u[k] + s * w[k]) for k in range(3)
        )

    def start_point(self) -> tuple[float, float, float]:
        """Where the circle starts [m, NED]."""
        return self.point_at_sweep(0.0)

    def end_point(self) -> tuple[float, float, float]:
        """Where the circle ends, after the full sweep [m, NED]."""
        return self.point_at_sweep(self.sweep_rad)


class Hover(_Overrides):
    """Hold ``position`` [m, NED] for ``duration_s`` seconds."""

    type: Literal["hover"] = "hover"
    position: Vec3
    duration_s: NonNegative

    @field_validator("speed")
    @classmethod
    def _no_travel(cls, speed: float | None) -> float | None:
        if speed is not None and speed != 0.0:
            raise ValueError(f"a hover does not travel: speed must be 0 or absent (got {speed})")
        return speed

    def start_point(self) -> tuple[float, float, float]:
        """The hover position [m, NED]."""
        return tuple(map(float, self.position))  # type: ignore[return-value]

    def end_point(self) -> tuple[float, float, float]:
        """The hover position [m, NED]."""
        return self.start_point()


Segment = Annotated[Line | Circle | Hover, Field(discriminator="type")]
SEGMENT_TYPES = ("line", "circle", "hover")


class Defaults(_Strict):
    """Mission-wide guidance coefficients: eta_trav [m/s], eta_conv [m/s], k_f [1/m]."""

    speed: Positive = 0.2
    convergence_speed: Positive = 0.2
    k_f: Positive = 8.0


class CylinderObstacle(_Strict):
    """Vertical cylinder standing on the ground: ``center`` [n, e] m, ``radius`` m, top at
    ``height`` m above ground (down = -height)."""

    type: Literal["cylinder"] = "cylinder"
    center: Vec2
    radius: Positive
    height: Positive


class BoxObstacle(_Strict):
    """Axis-aligned box from ``min`` to ``max`` [n, e, d] m."""

    type: Literal["box"] = "box"
    min: Vec3
    max: Vec3

    @field_validator("max")
    @classmethod
    def _ordered(cls, hi: tuple[float, float, float], info: ValidationInfo):
        lo = info.data.get("min")
        if lo is not None:
            for axis, a, b in zip("ned", lo, hi, strict=True):
                if not b > a:
                    raise ValueError(f"must be greater than min on every axis ({axis}: {b} <= {a})")
        return hi


Obstacle = Annotated[CylinderObstacle | BoxObstacle, Field(discriminator="type")]
OBSTACLE_TYPES = ("cylinder", "box")


class Geofence(_Strict):
    """Where the mission may go: horizontal distance from home [m], altitude band [m above
    home] and optionally a polygon of [n, e] vertices [m] (inclusion area)."""

    max_horizontal_m: Positive
    max_altitude_m: Positive
    min_altitude_m: Finite = 0.0
    polygon: list[Vec2] | None = None

    @field_validator("polygon")
    @classmethod
    def _polygon(cls, poly: list[tuple[float, float]] | None):
        if poly is not None and len(poly) < 3:
            raise ValueError(f"needs at least 3 vertices (got {len(poly)})")
        return poly

    @model_validator(mode="after")
    def _band(self) -> Geofence:
        if not self.min_altitude_m < self.max_altitude_m:
            raise ValueError(
                f"min_altitude_m ({self.min_altitude_m}) must be below "
                f"max_altitude_m ({self.max_altitude_m})"
            )
        return self


class Home(_Strict):
    """Geodetic origin of the local NED frame (WGS-84 degrees, altitude AMSL metres)."""

    lat_deg: Annotated[Finite, Field(ge=-90.0, le=90.0)]
    lon_deg: Annotated[Finite, Field(ge=-180.0, le=180.0)]
    alt_m: Finite = 0.0


class SpeedChange(_Strict):
    """A scheduled eta_trav change (reactive coefficients, thesis Fig. 5.2): at ``t_s``
    seconds after the mission start set eta_trav to ``speed`` m/s (negative = fly back),
    blending over ``ramp_s`` seconds; ``speed`` null returns to the planned speeds."""

    t_s: NonNegative
    speed: Finite | None
    ramp_s: NonNegative = 0.0


class Mission(_Strict):
    """An ordered path of segments plus metadata; see the module docstring."""

    schema_id: Literal["streamline.mission/1"] = Field(SCHEMA_ID, alias="schema")
    name: str = Field(min_length=1)
    defaults: Defaults = Field(default_factory=Defaults)
    segments: list[Segment] = Field(min_length=1)
    obstacles: list[Obstacle] = Field(default_factory=list)
    geofence: Geofence | None = None
    home: Home | None = None
    finish: Literal["land", "hold"] = "land"
    speed_schedule: list[SpeedChange] = Field(default_factory=list)

    @field_validator("speed_schedule")
    @classmethod
    def _sorted(cls, schedule: list[SpeedChange]) -> list[SpeedChange]:
        times = [c.t_s for c in schedule]
        if times != sorted(times):
            raise ValueError(f"entries must be in time order (t_s = {times})")
        return schedule
