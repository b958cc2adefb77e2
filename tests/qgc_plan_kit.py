"""A QGroundControl 4.x ``.plan`` file for the tests of `gcs mission import/export` and the web
API's /api/missions/import (tests/test_mission_plan_cli.py, tests/test_web_api.py).

Home at `HOME` (lat deg, lon deg, AMSL m); the numbers are chosen so the local positions are
known: waypoints at home and 10 m north (5 m up), a 4 s loiter-time there, a speed change,
1.5 loiter turns (radius 3 m, counter-clockwise) centred 13 m north, land at home; a 40 m
geofence circle (and optionally a 60 x 120 m polygon) and one rally point.
"""

from __future__ import annotations

import math

HOME = (47.3977419, 8.5455938, 488.0)
R_EARTH = 6_371_000.0


def north_of(lat0: float, metres: float) -> float:
    """The latitude [deg] `metres` north of lat0 on the spherical earth."""
    return lat0 + math.degrees(metres / R_EARTH)


def qgc_plan(*, fence_polygon: bool = True, hover_speed_m_s: float = 1.0) -> dict:
    """The plan as QGroundControl writes it; `fence_polygon` adds the inclusion polygon,
    `hover_speed_m_s` is the mission's hoverSpeed."""
    lat0, lon0, alt0 = HOME
    lat10 = north_of(lat0, 10.0)
    item = {"AMSLAltAboveTerrain": None, "Altitude": 5, "AltitudeMode": 1,
            "autoContinue": True, "frame": 3, "type": "SimpleItem"}
    items = [
        {**item, "command": 22, "doJumpId": 1, "params": [0, 0, 0, None, 0, 0, 5]},
        {**item, "command": 16, "doJumpId": 2, "params": [0, 0, 0, None, lat0, lon0, 5]},
        {**item, "command": 16, "doJumpId": 3, "params": [0, 0, 0, None, lat10, lon0, 5]},
        {**item, "command": 19, "doJumpId": 4, "params": [4, 0, 2, None, lat10, lon0, 5]},
        {**item, "command": 178, "doJumpId": 5, "frame": 2,
         "params": [1, 0.5, -1, 0, 0, 0, 0]},
        {**item, "command": 18, "doJumpId": 6,
         "params": [1.5, 0, -3, None, north_of(lat0, 13.0), lon0, 5]},
        {**item, "command": 21, "doJumpId": 7, "params": [0, 0, 0, None, lat0, lon0, 0]},
    ]
    polygons = []
    if fence_polygon:
        d = math.degrees(30.0 / R_EARTH)
        e = math.degrees(60.0 / (R_EARTH * math.cos(math.radians(lat0))))
        polygons = [{"inclusion": True, "version": 1, "polygon": [
            [lat0 - d, lon0 - e], [lat0 + d, lon0 - e], [lat0 + d, lon0 + e],
            [lat0 - d, lon0 + e]]}]
    return {
        "fileType": "Plan",
        "geoFence": {
            "circles": [{"circle": {"center": [lat0, lon0], "radius": 40}, "inclusion": True,
                         "version": 1}],
            "polygons": polygons,
            "version": 2,
        },
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": 15, "firmwareType": 12, "globalPlanAltitudeMode": 1,
            "hoverSpeed": hover_speed_m_s, "items": items,
            "plannedHomePosition": [lat0, lon0, alt0], "vehicleType": 2, "version": 2,
        },
        "rallyPoints": {"points": [[lat0, lon0, 10]], "version": 2},
        "version": 1,
    }
