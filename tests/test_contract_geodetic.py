"""contract.geodetic: PX4's azimuthal-equidistant local frame, checked by its defining
properties (great-circle distance and bearing from the origin are preserved), round trips,
the antimeridian and bad input."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contract.geodetic import (
    EARTH_RADIUS_M,
    GeodeticError,
    GeodeticOrigin,
    default_origin,
    geodetic_to_ned,
    ned_to_geodetic,
    parse_origin,
)

ZURICH = GeodeticOrigin(47.397742, 8.545594, 488.0)


def test_origin_maps_to_zero():
    assert geodetic_to_ned(ZURICH, ZURICH.lat_deg, ZURICH.lon_deg, ZURICH.alt_m) == (0.0, 0.0, 0.0)
    assert ned_to_geodetic(ZURICH, 0.0, 0.0, 0.0) == (ZURICH.lat_deg, ZURICH.lon_deg, 488.0)


def test_one_arc_minute_north_is_sphere_arc_length():
    # On PX4's sphere a latitude offset maps to exactly R * dlat along the meridian.
    n, e, d = geodetic_to_ned(ZURICH, ZURICH.lat_deg + 1 / 60, ZURICH.lon_deg, ZURICH.alt_m)
    assert n == pytest.approx(EARTH_RADIUS_M * math.radians(1 / 60), rel=1e-9)
    assert abs(e) < 1e-6
    assert d == 0.0


def test_east_offset_scales_with_cos_latitude():
    _, e, _ = geodetic_to_ned(ZURICH, ZURICH.lat_deg, ZURICH.lon_deg + 0.001, ZURICH.alt_m)
    expected = EARTH_RADIUS_M * math.radians(0.001) * math.cos(math.radians(ZURICH.lat_deg))
    assert e == pytest.approx(expected, rel=1e-6)


def test_altitude_is_minus_down():
    _, _, d = geodetic_to_ned(ZURICH, ZURICH.lat_deg, ZURICH.lon_deg, 500.5)
    assert d == pytest.approx(-12.5)
    assert ned_to_geodetic(ZURICH, 0, 0, -12.5)[2] == pytest.approx(500.5)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(-500, 500),
    st.floats(-80, 80), st.floats(-179, 179),
)
def test_round_trip_within_a_millimetre(north, east, down, lat0, lon0):
    origin = GeodeticOrigin(lat0, lon0, 100.0)
    lat, lon, alt = ned_to_geodetic(origin, north, east, down)
    n2, e2, d2 = geodetic_to_ned(origin, lat, lon, alt)
    assert math.dist((north, east, down), (n2, e2, d2)) < 1e-3


def test_longitude_wraps_across_the_antimeridian():
    origin = GeodeticOrigin(0.0, 179.9999, 0.0)
    _, lon, _ = ned_to_geodetic(origin, 0.0, 100.0, 0.0)
    assert -180.0 <= lon < -179.99


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("47.3,8.5", "3 numbers"),
        ("47.3,abc,400", "could not convert"),
        ("95,8.5,400", "latitude must be in [-90, 90]"),
        ("47,181,400", "longitude must be in [-180, 180]"),
        ("47,8,nan", "altitude must be finite"),
    ],
)
def test_parse_origin_errors_name_the_problem(text, fragment):
    with pytest.raises(GeodeticError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        parse_origin(text)


def test_parse_origin_ok():
    assert parse_origin(" 47.397742, 8.545594 ,488") == ZURICH


def test_bad_point_is_refused():
    with pytest.raises(GeodeticError, match="latitude"):
        geodetic_to_ned(ZURICH, 91.0, 0.0, 0.0)


def _haversine_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * EARTH_RADIUS_M * math.asin(math.sqrt(a))


def _initial_bearing_deg(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dl = math.radians(lon2 - lon1)
    y = math.sin(dl) * math.cos(p2)
    x = math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl)
    return math.degrees(math.atan2(y, x)) % 360.0


@pytest.mark.parametrize("lat0", [0.0, 47.397742, -33.9, 70.0])
@pytest.mark.parametrize("bearing_deg", [0.0, 45.0, 135.0, 270.0])
@pytest.mark.parametrize("range_m", [3.0, 1000.0, 20000.0])
def test_distance_and_bearing_from_origin_are_preserved(lat0, bearing_deg, range_m):
    origin = GeodeticOrigin(lat0, 8.5, 400.0)
    b = math.radians(bearing_deg)
    lat, lon, alt = ned_to_geodetic(origin, range_m * math.cos(b), range_m * math.sin(b), -30.0)
    assert _haversine_m(lat0, 8.5, lat, lon) == pytest.approx(range_m, rel=1e-9, abs=1e-6)
    assert _initial_bearing_deg(lat0, 8.5, lat, lon) == pytest.approx(bearing_deg % 360, abs=1e-6)
    assert alt == pytest.approx(430.0)


def test_round_trip_and_known_scale():
    o = default_origin()
    for p in [(0.0, 0.0, 0.0), (12.5, -7.25, -3.0), (-250.0, 900.0, 10.0)]:
        back = geodetic_to_ned(o, *ned_to_geodetic(o, *p))
        assert back == pytest.approx(p, abs=1e-8)
    # One arc-second of latitude on the 6371 km sphere is 30.887 m.
    n, e, d = geodetic_to_ned(o, o.lat_deg + 1 / 3600, o.lon_deg, o.alt_m)
    assert n == pytest.approx(30.887, abs=0.001)
    assert abs(e) < 1e-9 and d == 0.0


def test_longitude_difference_wraps_across_the_antimeridian_eastward():
    o = GeodeticOrigin(10.0, 179.9999)
    n, e, _ = geodetic_to_ned(o, 10.0, -179.9999, 0.0)
    assert abs(n) < 0.01
    assert e == pytest.approx(21.9, abs=0.1)  # 0.0002 deg of longitude at 10 deg N, eastward


@pytest.mark.parametrize(
    "kw, word",
    [({"lat_deg": 91.0, "lon_deg": 0.0}, "latitude"), ({"lat_deg": 0.0, "lon_deg": 200.0},
     "longitude"), ({"lat_deg": float("nan"), "lon_deg": 0.0}, "latitude"),
     ({"lat_deg": 90.0, "lon_deg": 0.0}, "inside"), ({"lat_deg": 0.0, "lon_deg": 0.0,
     "alt_m": float("inf")}, "altitude")],
)
def test_bad_origin_says_what(kw, word):
    with pytest.raises(GeodeticError, match=word):
        GeodeticOrigin(**kw)
