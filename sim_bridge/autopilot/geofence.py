"""Geofence geometry and checks as PX4's navigator makes them (plain data in, no I/O).

PX4 release/1.17, ``src/modules/navigator/geofence.cpp`` (``Geofence::_updateFence``,
``checkPointAgainstAllGeofences``, ``insidePolygon``, ``insideCircle``) and
``geofence_params.c``:

- A fence upload (MAVLink mission type 1) is a run of MAV_CMD_NAV_FENCE_* items. A polygon is
  ``vertex_count`` (param1 of its vertices) consecutive POLYGON_VERTEX_INCLUSION (5001) or
  _EXCLUSION (5002) items; a circle is one CIRCLE_INCLUSION (5003) / _EXCLUSION (5004) item
  with the radius [m] in param1; RETURN_POINT (5000) is skipped; a polygon with 0 vertices is
  skipped.
- An area that does not contain home is discarded ("Geofence invalid, doesn't contain Home
  position"), and so is one that does not contain the vehicle while it flies with GF_ACTION
  not None ("... doesn't contain current vehicle position").
- A point passes when it is inside every inclusion area and outside every exclusion area (an
  empty fence passes everything); the polygon test is PNPOLY on (lat, lon) degrees with the
  longitude as abscissa, exactly PX4's comparison; a circle contains a point strictly closer
  than its radius (PX4 projects both about a reference point; here about the tested point).
- GF_MAX_HOR_DIST / GF_MAX_VER_DIST (> 0 enable them): a breach at a horizontal distance from
  home >= the limit, or a height above home >= the limit (PX4 keeps ``dist < max`` inside).

Positions are geodetic: latitude/longitude in degrees, altitude in metres AMSL (the origin's
datum). Distances are metres on PX4's sphere (``contract.geodetic``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

from contract.geodetic import GeodeticOrigin, geodetic_to_ned

FENCE_RETURN_POINT = 5000
FENCE_POLYGON_INCLUSION = 5001
FENCE_POLYGON_EXCLUSION = 5002
FENCE_CIRCLE_INCLUSION = 5003
FENCE_CIRCLE_EXCLUSION = 5004
_CIRCLES = frozenset({FENCE_CIRCLE_INCLUSION, FENCE_CIRCLE_EXCLUSION})
_POLYGONS = frozenset({FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION})
_INCLUSIONS = frozenset({FENCE_POLYGON_INCLUSION, FENCE_CIRCLE_INCLUSION})

HOME_INVALID_TEXT = "Geofence invalid, doesn't contain Home position"
POSITION_INVALID_TEXT = "Geofence invalid, doesn't contain current vehicle position"


class FenceItem(Protocol):
    """What a fence item carries (``sim_bridge.autopilot.MissionItem`` has it)."""

    command: int
    param1: float
    lat_deg: float
    lon_deg: float


LatLon = tuple[float, float]
"""(latitude deg, longitude deg)."""
Geo = tuple[float, float, float]
"""(latitude deg, longitude deg, altitude m AMSL)."""


@dataclass(frozen=True, slots=True)
class FenceArea:
    """One polygon or circle of an uploaded fence.

    command: the MAV_CMD_NAV_FENCE_* kind; vertices: (lat, lon) degrees, the polygon's corners
    in upload order or the circle's centre; radius_m: the circle's radius [m] (0 for polygons).
    """

    command: int
    vertices: tuple[LatLon, ...]
    radius_m: float = 0.0

    @property
    def inclusion(self) -> bool:
        """The vehicle must stay inside (else: outside)."""
        return self.command in _INCLUSIONS

    @property
    def is_circle(self) -> bool:
        """A circle (else a polygon)."""
        return self.command in _CIRCLES

    def contains(self, lat_deg: float, lon_deg: float) -> bool:
        """The point lies inside the polygon / strictly inside the circle."""
        if self.is_circle:
            return inside_circle(self.vertices[0], self.radius_m, lat_deg, lon_deg)
        return inside_polygon(self.vertices, lat_deg, lon_deg)

    def passes(self, lat_deg: float, lon_deg: float) -> bool:
        """The point satisfies this area (inside an inclusion, outside an exclusion)."""
        return self.contains(lat_deg, lon_deg) == self.inclusion


@dataclass(frozen=True, slots=True)
class Breach:
    """Which parts of the geofence a point violates (PX4's geofence_result flags)."""

    max_dist: bool = False
    max_alt: bool = False
    custom: bool = False

    @property
    def any(self) -> bool:
        """Some part is violated."""
        return self.max_dist or self.max_alt or self.custom

    def texts(self) -> list[str]:
        """PX4's STATUSTEXTs for it (commander ``geofenceCheck.cpp``, mavlink_log_critical)."""
        out = []
        if self.max_dist:
            out.append("Geofence: exceeding maximum distance to Home")
        if self.max_alt:
            out.append("Geofence: exceeding maximum altitude above Home")
        if self.custom:
            out.append("Geofence: approaching or outside geofence")
        return out


def parse_fence(items: Sequence[FenceItem]) -> list[FenceArea]:
    """The areas of a fence upload, in upload order (``Geofence::_updateFence``)."""
    areas: list[FenceArea] = []
    seq = 0
    while seq < len(items):
        item = items[seq]
        cmd = int(item.command)
        if cmd in _CIRCLES:
            areas.append(FenceArea(cmd, ((item.lat_deg, item.lon_deg),), float(item.param1)))
            seq += 1
        elif cmd in _POLYGONS:
            count = int(item.param1) if math.isfinite(item.param1) else 0
            if count <= 0:
                seq += 1  # PX4: "Polygon with 0 vertices. Skipping"
                continue
            run = items[seq:seq + count]
            areas.append(FenceArea(cmd, tuple((v.lat_deg, v.lon_deg) for v in run)))
            seq += count
        else:
            seq += 1  # FENCE_RETURN_POINT, or anything else PX4 does not handle
    return areas


def inside_polygon(vertices: Sequence[LatLon], lat_deg: float, lon_deg: float) -> bool:
    """PNPOLY (W. R. Franklin) on degrees as PX4's ``Geofence::insidePolygon`` writes it."""
    inside = False
    n = len(vertices)
    j = n - 1
    for i in range(n):
        lat_i, lon_i = vertices[i]
        lat_j, lon_j = vertices[j]
        if (lon_i >= lon_deg) != (lon_j >= lon_deg) and (
            lat_deg <= (lat_j - lat_i) * (lon_deg - lon_i) / (lon_j - lon_i) + lat_i
        ):
            inside = not inside
        j = i
    return inside


def inside_circle(centre: LatLon, radius_m: float, lat_deg: float, lon_deg: float) -> bool:
    """Strictly closer than ``radius_m`` to ``centre`` (``Geofence::insideCircle``)."""
    n, e, _ = geodetic_to_ned(GeodeticOrigin(lat_deg, lon_deg), centre[0], centre[1], 0.0)
    return n * n + e * e < radius_m * radius_m


def inside_areas(areas: Iterable[FenceArea], lat_deg: float, lon_deg: float) -> bool:
    """Every area passes (``isInsidePolygonOrCircle``; no areas: True)."""
    return all(area.passes(lat_deg, lon_deg) for area in areas)


def horizontal_distance_m(a: Geo | LatLon, b: Geo | LatLon) -> float:
    """Horizontal distance between two geodetic points [m]."""
    n, e, _ = geodetic_to_ned(GeodeticOrigin(a[0], a[1]), b[0], b[1], 0.0)
    return math.hypot(n, e)


def check_point(areas: Sequence[FenceArea], point: Geo, home: Geo | None,
                max_hor_m: float, max_ver_m: float) -> Breach:
    """What ``point`` violates: GF_MAX_HOR_DIST / GF_MAX_VER_DIST around ``home`` (skipped when
    home is None or the limit is <= 0) and the uploaded areas."""
    lat, lon, alt = point
    max_dist = max_alt = False
    if home is not None and max_hor_m > 0:
        max_dist = not horizontal_distance_m(home, point) < max_hor_m
    if home is not None and max_ver_m > 0:
        max_alt = not (alt - home[2]) < max_ver_m
    return Breach(max_dist, max_alt, not inside_areas(areas, lat, lon))


def accept_areas(areas: Sequence[FenceArea], home: Geo | None, flying_at: Geo | None
                 ) -> tuple[list[FenceArea], list[str]]:
    """The areas PX4 keeps from an upload and the texts for the ones it discards.

    home: None when home is not valid (no home check); flying_at: the vehicle's position when
    it is airborne and GF_ACTION is not None (else None: no current-position check).
    """
    kept: list[FenceArea] = []
    texts: list[str] = []
    for area in areas:
        ok = True
        if home is not None and not area.passes(home[0], home[1]):
            texts.append(HOME_INVALID_TEXT)
            ok = False
        if flying_at is not None and not area.passes(flying_at[0], flying_at[1]):
            texts.append(POSITION_INVALID_TEXT)
            ok = False
        if ok:
            kept.append(area)
    return kept, texts
