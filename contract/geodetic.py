"""The one conversion between geodetic coordinates and PX4's local NED frame.

The local frame is PX4's: north-east-down metres with its origin at a ``GeodeticOrigin`` (the
estimator origin that GPS_GLOBAL_ORIGIN reports; in the simulator, the home given with
``--home``). Horizontally it is the azimuthal equidistant projection on a sphere of radius
``EARTH_RADIUS_M``, as PX4's ``MapProjection`` (``src/lib/geo``) computes it, so a mission item
or a .plan waypoint lands where PX4 would fly it. Distance and bearing from the origin are
exact on that sphere; against WGS-84 the scale differs by up to about 0.3 % (as in PX4).
Vertically: ``alt_m = origin.alt_m - down_m`` (the origin's altitude datum, AMSL for PX4).

Longitudes may straddle the antimeridian: differences are wrapped into [-180, 180) degrees and
returned longitudes lie in [-180, 180). Every function takes the origin first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_371_000.0
"""Mean Earth radius of PX4's map projection (CONSTANTS_RADIUS_OF_EARTH) [m]."""

# PX4 SITL's default home (Zurich); used when nothing else names an origin.
PX4_SITL_HOME_LAT_DEG = 47.397742
PX4_SITL_HOME_LON_DEG = 8.545594
PX4_SITL_HOME_ALT_M = 488.0


class GeodeticError(ValueError):
    """A geodetic coordinate or origin is out of range or not finite; the message names it."""


def check_lat_lon(lat_deg: float, lon_deg: float, where: str = "position") -> None:
    """Raise GeodeticError unless -90 <= lat <= 90 and -180 <= lon <= 180 [deg], finite."""
    if not (math.isfinite(lat_deg) and -90.0 <= lat_deg <= 90.0):
        raise GeodeticError(f"{where}: latitude must be in [-90, 90] deg, got {lat_deg}")
    if not (math.isfinite(lon_deg) and -180.0 <= lon_deg <= 180.0):
        raise GeodeticError(f"{where}: longitude must be in [-180, 180] deg, got {lon_deg}")


@dataclass(frozen=True, slots=True)
class GeodeticOrigin:
    """The geodetic point at local NED (0, 0, 0): latitude/longitude [deg], altitude [m].

    The latitude must lie strictly between the poles (north and east are undefined there).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        check_lat_lon(self.lat_deg, self.lon_deg, where="origin")
        if abs(self.lat_deg) == 90.0:
            raise GeodeticError(
                f"origin: latitude must be inside (-90, 90) deg, got {self.lat_deg}"
            )
        if not math.isfinite(self.alt_m):
            raise GeodeticError(f"origin: altitude must be finite, got {self.alt_m}")


def default_origin() -> GeodeticOrigin:
    """PX4 SITL's default home, for files that need a geodetic origin when none is given."""
    return GeodeticOrigin(PX4_SITL_HOME_LAT_DEG, PX4_SITL_HOME_LON_DEG, PX4_SITL_HOME_ALT_M)


def parse_origin(text: str) -> GeodeticOrigin:
    """Parse ``"lat,lon,alt"`` (degrees, degrees, metres AMSL) as given on the command line."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 3:
        raise GeodeticError(f"home must be 'lat,lon,alt' (3 numbers), got {text!r}")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError as exc:
        raise GeodeticError(f"home {text!r}: {exc}") from exc
    return GeodeticOrigin(lat, lon, alt)


def wrap_deg(angle_deg: float) -> float:
    """Angle wrapped into [-180, 180) degrees."""
    return (angle_deg + 180.0) % 360.0 - 180.0


def geodetic_to_ned(
    origin: GeodeticOrigin, lat_deg: float, lon_deg: float, alt_m: float
) -> tuple[float, float, float]:
    """Geodetic point (lat [deg], lon [deg], alt [m], the origin's datum) -> local NED [m]."""
    check_lat_lon(lat_deg, lon_deg)
    if not math.isfinite(alt_m):
        raise GeodeticError(f"position: altitude must be finite, got {alt_m}")
    lat0 = math.radians(origin.lat_deg)
    lat = math.radians(lat_deg)
    d_lon = math.radians(wrap_deg(lon_deg - origin.lon_deg))
    sin_lat0, cos_lat0 = math.sin(lat0), math.cos(lat0)
    sin_lat, cos_lat = math.sin(lat), math.cos(lat)
    cos_d_lon = math.cos(d_lon)
    c = math.acos(min(1.0, max(-1.0, sin_lat0 * sin_lat + cos_lat0 * cos_lat * cos_d_lon)))
    k = c / math.sin(c) if c > 1e-12 else 1.0
    north_m = k * (cos_lat0 * sin_lat - sin_lat0 * cos_lat * cos_d_lon) * EARTH_RADIUS_M
    east_m = k * cos_lat * math.sin(d_lon) * EARTH_RADIUS_M
    return north_m, east_m, origin.alt_m - alt_m


def ned_to_geodetic(
    origin: GeodeticOrigin, north_m: float, east_m: float, down_m: float
) -> tuple[float, float, float]:
    """Local NED point [m] -> geodetic (lat [deg], lon [deg] in [-180, 180), alt [m])."""
    for name, v in (("north", north_m), ("east", east_m), ("down", down_m)):
        if not math.isfinite(v):
            raise GeodeticError(f"local position: {name} must be finite, got {v}")
    x = north_m / EARTH_RADIUS_M
    y = east_m / EARTH_RADIUS_M
    c = math.hypot(x, y)
    if c < 1e-15:
        return origin.lat_deg, origin.lon_deg, origin.alt_m - down_m
    lat0 = math.radians(origin.lat_deg)
    sin_c, cos_c = math.sin(c), math.cos(c)
    sin_lat0, cos_lat0 = math.sin(lat0), math.cos(lat0)
    lat = math.asin(max(-1.0, min(1.0, cos_c * sin_lat0 + x * sin_c * cos_lat0 / c)))
    d_lon = math.atan2(y * sin_c, c * cos_lat0 * cos_c - x * sin_lat0 * sin_c)
    return math.degrees(lat), wrap_deg(origin.lon_deg + math.degrees(d_lon)), origin.alt_m - down_m
