"""The geofence geometry and Return's destination choice, as PX4's navigator computes them
(sim_bridge.autopilot.geofence, sim_bridge.autopilot.rtl_destination; pure, no simulator)."""

from __future__ import annotations

import pytest

from contract.geodetic import GeodeticOrigin, ned_to_geodetic
from sim_bridge.autopilot import MissionItem
from sim_bridge.autopilot.geofence import (
    FENCE_CIRCLE_EXCLUSION,
    FENCE_CIRCLE_INCLUSION,
    FENCE_POLYGON_EXCLUSION,
    FENCE_POLYGON_INCLUSION,
    FENCE_RETURN_POINT,
    HOME_INVALID_TEXT,
    POSITION_INVALID_TEXT,
    FenceArea,
    accept_areas,
    check_point,
    inside_circle,
    inside_polygon,
    parse_fence,
)
from sim_bridge.autopilot.rtl_destination import (
    MAX_DIST_FROM_HOME_FOR_LAND_APPROACHES,
    choose_destination,
)

HOME = GeodeticOrigin(47.397742, 8.545594, 488.0)


def _geo(north: float, east: float, up: float = 0.0) -> tuple[float, float, float]:
    return ned_to_geodetic(HOME, north, east, -up)


def _ll(north: float, east: float) -> tuple[float, float]:
    lat, lon, _ = _geo(north, east)
    return lat, lon


# -- polygons -------------------------------------------------------------------------------

UNIT_SQUARE = [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)]
# a "U" open towards north between lon 1 and 2, above lat 1 (concave)
U_SHAPE = [(0.0, 0.0), (0.0, 3.0), (3.0, 3.0), (3.0, 2.0), (1.0, 2.0), (1.0, 1.0), (3.0, 1.0),
           (3.0, 0.0)]


@pytest.mark.parametrize("lat, lon, inside", [
    (0.5, 0.5, True), (0.01, 0.99, True), (1.5, 0.5, False), (0.5, -0.01, False),
    (-0.5, 0.5, False), (0.5, 1.01, False)])
def test_convex_square(lat, lon, inside):
    assert inside_polygon(UNIT_SQUARE, lat, lon) is inside


@pytest.mark.parametrize("lat, lon, inside", [
    (0.5, 1.5, True),   # the base of the U, below the notch
    (2.0, 0.5, True),   # left arm
    (2.0, 2.5, True),   # right arm
    (2.0, 1.5, False),  # in the notch: inside the hull, outside the polygon
    (2.9, 1.01, False),
    (3.1, 0.5, False)])
def test_concave_u_shape(lat, lon, inside):
    assert inside_polygon(U_SHAPE, lat, lon) is inside


def test_vertex_order_does_not_matter():
    for lat, lon in [(0.5, 1.5), (2.0, 1.5), (2.0, 2.5)]:
        assert inside_polygon(U_SHAPE[::-1], lat, lon) == inside_polygon(U_SHAPE, lat, lon)


@pytest.mark.parametrize("lat, lon, inside", [
    (0.0, 0.0, True), (0.0005, -0.0005, True), (-0.0009, 0.0009, True),
    (0.0015, 0.0, False), (-0.0005, 0.0011, False), (-0.0011, -0.0005, False)])
def test_square_across_the_equator_and_greenwich(lat, lon, inside):
    """Signs change inside the polygon: lat/lon straddle 0 (PX4 compares plain degrees)."""
    square = [(-0.001, -0.001), (-0.001, 0.001), (0.001, 0.001), (0.001, -0.001)]
    assert inside_polygon(square, lat, lon) is inside


@pytest.mark.parametrize("north, east, inside", [
    (0.0, 0.0, True), (19.0, -19.0, True), (-19.9, 19.9, True),
    (20.5, 0.0, False), (0.0, -20.5, False), (-25.0, 25.0, False)])
def test_square_around_home_in_metres(north, east, inside):
    """A 40 m square around home (the local origin: north/east change sign inside)."""
    square = [_ll(n, e) for n, e in [(-20, -20), (-20, 20), (20, 20), (20, -20)]]
    assert inside_polygon(square, *_ll(north, east)) is inside


# -- circles --------------------------------------------------------------------------------

@pytest.mark.parametrize("north, east, inside", [
    (0.0, 0.0, True), (49.9, 0.0, True), (0.0, -49.9, True), (35.0, 35.0, True),
    (50.1, 0.0, False), (-36.0, 36.0, False), (0.0, 80.0, False)])
def test_circle_of_50_m(north, east, inside):
    assert inside_circle(_ll(0, 0), 50.0, *_ll(north, east)) is inside


def test_exclusion_areas_invert_the_test():
    square = tuple(_ll(n, e) for n, e in [(10, 10), (10, 20), (20, 20), (20, 10)])
    excl_poly = FenceArea(FENCE_POLYGON_EXCLUSION, square)
    excl_circle = FenceArea(FENCE_CIRCLE_EXCLUSION, (_ll(-30, 0),), 5.0)
    incl_circle = FenceArea(FENCE_CIRCLE_INCLUSION, (_ll(0, 0),), 50.0)
    assert not excl_poly.inclusion and excl_poly.contains(*_ll(15, 15))
    assert not excl_poly.passes(*_ll(15, 15)) and excl_poly.passes(*_ll(5, 15))
    assert not excl_circle.passes(*_ll(-31, 2)) and excl_circle.passes(*_ll(-36, 0))
    areas = [incl_circle, excl_poly, excl_circle]
    home = _geo(0, 0)
    for (n, e), breach in [((0, 0), False), ((15, 15), True), ((-30, 1), True),
                           ((-40, 0), False), ((0, 51), True)]:
        got = check_point(areas, _geo(n, e, 5.0), home, 0.0, 0.0)
        assert got.custom is breach and got.any is breach and not got.max_dist
        assert got.texts() == (["Geofence: approaching or outside geofence"] if breach else [])


def test_max_distance_and_height_around_home():
    """PX4 keeps dist < GF_MAX_HOR_DIST and height < GF_MAX_VER_DIST inside."""
    home = _geo(0, 0)
    assert not check_point([], _geo(29.9, 0, 9.9), home, 30.0, 10.0).any
    far = check_point([], _geo(0, 30.1, 2), home, 30.0, 10.0)
    assert far.max_dist and not far.max_alt and not far.custom
    assert far.texts() == ["Geofence: exceeding maximum distance to Home"]
    high = check_point([], _geo(1, 1, 10.0), home, 30.0, 10.0)
    assert high.max_alt and not high.max_dist
    assert high.texts() == ["Geofence: exceeding maximum altitude above Home"]
    assert not check_point([], _geo(500, 0, 100), home, 0.0, 0.0).any  # 0 disables them


# -- uploads --------------------------------------------------------------------------------

def _item(seq: int, cmd: int, north: float, east: float, p1: float) -> MissionItem:
    lat, lon = _ll(north, east)
    return MissionItem(seq=seq, frame=6, command=cmd, param1=p1, lat_deg=lat, lon_deg=lon)


def test_parse_fence_groups_vertices_by_vertex_count():
    items = [_item(0, FENCE_RETURN_POINT, 0, 0, 0),
             *[_item(1 + i, FENCE_POLYGON_INCLUSION, n, e, 4)
               for i, (n, e) in enumerate([(-20, -20), (-20, 20), (20, 20), (20, -20)])],
             _item(5, FENCE_POLYGON_EXCLUSION, 0, 0, 0),  # 0 vertices: skipped
             _item(6, FENCE_CIRCLE_EXCLUSION, 10, 10, 3.0),
             *[_item(7 + i, FENCE_POLYGON_EXCLUSION, n, e, 3)
               for i, (n, e) in enumerate([(-5, -5), (-5, 5), (5, 0)])]]
    areas = parse_fence(items)
    assert [a.command for a in areas] == [FENCE_POLYGON_INCLUSION, FENCE_CIRCLE_EXCLUSION,
                                          FENCE_POLYGON_EXCLUSION]
    assert len(areas[0].vertices) == 4 and len(areas[2].vertices) == 3
    assert areas[1].radius_m == 3.0 and areas[1].is_circle


def test_areas_without_home_or_the_flying_vehicle_are_discarded():
    around_home = FenceArea(FENCE_CIRCLE_INCLUSION, (_ll(0, 0),), 30.0)
    elsewhere = FenceArea(FENCE_CIRCLE_INCLUSION, (_ll(100, 0),), 30.0)
    on_home = FenceArea(FENCE_CIRCLE_EXCLUSION, (_ll(2, 0),), 5.0)
    kept, texts = accept_areas([around_home, elsewhere, on_home], _geo(0, 0), None)
    assert kept == [around_home] and texts == [HOME_INVALID_TEXT, HOME_INVALID_TEXT]
    small = FenceArea(FENCE_CIRCLE_INCLUSION, (_ll(0, 0),), 10.0)
    kept, texts = accept_areas([around_home, small], _geo(0, 0), _geo(20, 0, 5))
    assert kept == [around_home] and texts == [POSITION_INVALID_TEXT]


# -- Return destination ---------------------------------------------------------------------

HOME_NED = (0.0, 0.0, 0.0)


def test_rtl_type_0_home_unless_a_rally_point_is_closer_by_2_m():
    here = (30.0, 0.0, -5.0)
    got = choose_destination(here, HOME_NED, [(30.0, 20.0, 0.0), (25.0, 0.0, 0.0)], 0)
    assert (got.kind, got.index, got.ned) == ("rally", 1, (25.0, 0.0, 0.0))
    # 29 m from the vehicle vs 30 m to home: not closer by MIN_DIST_THRESHOLD (2 m)
    assert choose_destination(here, HOME_NED, [(30.0, 29.0, 0.0)], 0).kind == "home"
    assert choose_destination(here, HOME_NED, [(30.0, 27.9, 0.0)], 0).kind == "rally"
    assert choose_destination(here, HOME_NED, [], 0).kind == "home"


def test_rally_points_near_home_are_ignored_except_with_rtl_type_5():
    here = (8.0, 0.0, -5.0)
    near = (MAX_DIST_FROM_HOME_FOR_LAND_APPROACHES - 0.5, 0.0, 0.0)
    assert choose_destination(here, HOME_NED, [near], 0).kind == "home"
    assert choose_destination(here, HOME_NED, [near], 5).kind == "rally"


def test_rtl_types_1_2_5():
    here = (5.0, 0.0, -5.0)
    far = (0.0, 60.0, 0.0)
    assert choose_destination(here, HOME_NED, [far], 0).kind == "home"
    assert choose_destination(here, HOME_NED, [far], 1).kind == "rally"   # rally over home
    assert choose_destination(here, HOME_NED, [], 1).kind == "home"
    assert choose_destination(here, HOME_NED, [(5.0, 12.0, 0.0)], 2).kind == "home"
    nothing = choose_destination(here, HOME_NED, [], 5)
    assert nothing.kind == "here" and nothing.ned == here
