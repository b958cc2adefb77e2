"""A geofence and rally points as a MAVSDK user meets them: the fence is enforced, Return lands
at the rally point.

PX4 release/1.17 (``navigator/geofence.cpp``, ``navigator_main.cpp`` geofence_breach_check,
commander ``failsafe.cpp`` fromGfActParam, ``geofenceCheck.cpp``, ``rtl.cpp``):

- An inclusion polygon uploaded with MAVSDK's Geofence plugin; a mission with a waypoint
  outside it is acknowledged (the upload succeeds) but not valid: starting it is denied
  ("Geofence violation for waypoint 2").
- Flying out of the polygon with offboard velocity setpoints: GF_ACTION's default (2, Hold)
  takes over; the vehicle holds just past the fence, armed, and the ground gets PX4's
  "Geofence: approaching or outside geofence" and "Failsafe activated". A Return then lands
  at home.
- Rally points uploaded with MissionRaw: Return (RTL_TYPE 0) flies to the rally point closer
  than home and lands on it, not at home.

Each plugin is destroyed explicitly before the Mavsdk (gcs.offboard.mavsdk_lifetime).
"""

from __future__ import annotations

import asyncio
import math

from bridge_fixtures import Sampler
from client_kit import connect, first, latlon_of, rally_point, result_name, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.geofence import GeofenceAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.geofence import FenceType, GeofenceData, Point, Polygon
from mavsdk.plugins.mission import MissionError, MissionItem, MissionPlan
from mavsdk.plugins.offboard import VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode

from contract.geodetic import ned_to_geodetic
from sim_bridge.mavlink.config import PX4_SITL_HOME

SPEED = 2.0
FENCE_N = 15.0
"""The inclusion square spans +-FENCE_N [m] around home (the hexa's GF_MAX_HOR_DIST is 30)."""


def _waypoint(north: float, east: float, alt_m: float) -> MissionItem:
    lat, lon = latlon_of(north, east)
    return MissionItem(lat, lon, alt_m, 3.0, False, math.nan, math.nan,
                       MissionItem.CameraAction.NONE, math.nan, math.nan, 1.0, math.nan,
                       math.nan, MissionItem.VehicleAction.NONE)


def _destroy(*plugins) -> None:
    for plugin in plugins:
        plugin.destroy()


async def _take_off(action, telemetry, alt_m: float = 3.0) -> None:
    await first(telemetry.subscribe_health_all_ok(), bool, 20)
    await action.set_takeoff_altitude(alt_m)
    await action.arm()
    await action.takeoff()
    await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30)
    await asyncio.sleep(2.0 / SPEED)


async def test_leaving_the_inclusion_polygon_takes_gf_action_hold(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        fence, mission, offboard = GeofenceAsync(system), MissionAsync(system), OffboardAsync(
            system)
        texts = Sampler(telemetry.subscribe_status_text())
        try:
            square = [Point(*latlon_of(n, e)) for n, e in
                      [(-FENCE_N, -FENCE_N), (-FENCE_N, FENCE_N), (FENCE_N, FENCE_N),
                       (FENCE_N, -FENCE_N)]]
            await fence.upload_geofence(GeofenceData([Polygon(square, FenceType.INCLUSION)], []))
            # a mission leaving the fence: uploaded (ACCEPTED), then refused
            await mission.upload_mission(MissionPlan([_waypoint(5.0, 0.0, 3.0),
                                                      _waypoint(25.0, 0.0, 3.0)]))
            try:
                await mission.start_mission()
                raise AssertionError("a mission outside the geofence was started")
            except MissionError as err:
                assert result_name(err) in ("DENIED", "COMMAND_DENIED"), err
            await mission.clear_mission()

            await _take_off(action, telemetry)
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            await offboard.start()
            await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5)
            await offboard.set_velocity_ned(VelocityNedYaw(2.0, 0.0, 0.0, 0.0))
            await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 60)
            await asyncio.sleep(6.0 / SPEED)  # braked and settled on the hold point
            here = await truth_ned(telemetry)
            mode = await first(telemetry.subscribe_flight_mode(), timeout_s=5)
            armed = await first(telemetry.subscribe_armed(), timeout_s=5)
            print(f"geofence Hold at north {here[0]:.2f} m, east {here[1]:.2f} m "
                  f"(fence at {FENCE_N} m)")
            assert mode == FlightMode.HOLD and armed
            assert FENCE_N < here[0] < FENCE_N + 1.5 and abs(here[1]) < 0.5
            said = [t.text for t in texts.since(0.0)]
            assert "Geofence: approaching or outside geofence" in said, said
            assert "Failsafe activated" in said, said
            # the user escapes with a mode change: Return goes home and lands
            await offboard.stop()
            await action.return_to_launch()
            await first(telemetry.subscribe_armed(), lambda a: not a, 60)
            home = await truth_ned(telemetry)
            assert math.hypot(home[0], home[1]) < 1.0
        finally:
            await texts.close()
            _destroy(action, telemetry, fence, mission, offboard)


async def test_return_lands_at_the_rally_point_not_at_home(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry, raw = ActionAsync(system), TelemetryAsync(system), MissionRawAsync(
            system)
        try:
            rally = (20.0, 10.0)
            await raw.upload_rally_points([rally_point(0, *rally, 0.0),
                                           rally_point(1, -25.0, 0.0, 0.0)])
            await _take_off(action, telemetry)
            lat, lon, alt = ned_to_geodetic(PX4_SITL_HOME, 20.0, 0.0, -3.0)
            await action.goto_location(lat, lon, alt, float("nan"))
            # arrived and stopped (waiting on the flown state, not on a wall-clock time)
            await first(telemetry.subscribe_position_velocity_ned(),
                        lambda pv: pv.position.north_m > 19.5
                        and math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s) < 0.2, 90)
            await action.return_to_launch()
            await first(telemetry.subscribe_flight_mode(),
                        lambda m: m == FlightMode.RETURN_TO_LAUNCH, 10)
            await first(telemetry.subscribe_armed(), lambda a: not a, 90)
            here = await truth_ned(telemetry)
            miss = math.hypot(here[0] - rally[0], here[1] - rally[1])
            print(f"landed {miss:.2f} m from the rally point, "
                  f"{math.hypot(here[0], here[1]):.1f} m from home")
            assert miss < 1.0 and abs(here[2]) < 0.2
        finally:
            _destroy(action, telemetry, raw)
