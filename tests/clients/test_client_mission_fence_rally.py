"""A mission with a geofence and rally points, uploaded the way MAVSDK users (and QGC) do.

PX4 stores geofence (MISSION_TYPE 1) and rally (MISSION_TYPE 2) items next to the mission and
gives them back on download; AUTOPILOT_VERSION announces MAVLINK2, MISSION_FENCE,
MISSION_RALLY and FTP (QGC offers rally points only to MAVLink 2 vehicles), with non-zero
custom version hashes. The mission is then flown and must reach its waypoints and land.
"""

from __future__ import annotations

import math

from client_kit import connect, first, latlon_of, rally_point, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.geofence import GeofenceAsync
from mavsdk.asyncio.plugins.info import InfoAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.geofence import FenceType, GeofenceData, Point, Polygon
from mavsdk.plugins.mission import MissionItem, MissionPlan

SPEED = 3.0


def _item(north: float, east: float, alt_m: float,
          action=MissionItem.VehicleAction.NONE) -> MissionItem:
    lat, lon = latlon_of(north, east)
    return MissionItem(lat, lon, alt_m, 3.0, False, math.nan, math.nan,
                       MissionItem.CameraAction.NONE, math.nan, math.nan, 1.0, math.nan,
                       math.nan, action)


async def test_mission_with_fence_and_rally_uploaded_downloaded_and_flown(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        fence, raw, mission = GeofenceAsync(system), MissionRawAsync(system), MissionAsync(system)
        await first(telemetry.subscribe_health_all_ok(), bool, 20)
        # what QGC reads first
        version = await InfoAsync(system).get_version()
        assert version.flight_sw_git_hash.strip("0"), version
        # geofence: a 40 m square inclusion polygon around home
        square = [Point(*latlon_of(n, e)) for n, e in [(-20, -20), (-20, 20), (20, 20), (20, -20)]]
        await fence.upload_geofence(GeofenceData([Polygon(square, FenceType.INCLUSION)], []))
        got = await fence.download_geofence()
        assert len(got.polygons) == 1 and len(got.polygons[0].points) == 4
        assert abs(got.polygons[0].points[2].latitude_deg - square[2].latitude_deg) < 1e-7
        # rally points
        rally = [rally_point(0, 10.0, 10.0, 5.0), rally_point(1, -10.0, 5.0, 5.0)]
        await raw.upload_rally_points(rally)
        back = await raw.download_rallypoints()
        assert [(r.x, r.y, r.command) for r in back] == [(r.x, r.y, r.command) for r in rally]
        # the mission, flown
        plan = MissionPlan([_item(10.0, 0.0, 4.0), _item(10.0, 8.0, 4.0),
                            _item(0.0, 8.0, 4.0, MissionItem.VehicleAction.LAND)])
        await mission.upload_mission(plan)
        assert len((await mission.download_mission()).mission_items) == 3
        assert len(await raw.download_rallypoints()) == 2, "mission upload kept the rally"
        await action.arm()
        await mission.start_mission()
        await first(telemetry.subscribe_armed(), lambda a: not a, 90)
        assert await mission.is_mission_finished()
        here = await truth_ned(telemetry)
        print(f"landed {math.hypot(here[0], here[1] - 8.0):.2f} m from the last item")
        assert math.hypot(here[0], here[1] - 8.0) < 1.0 and abs(here[2]) < 0.2
