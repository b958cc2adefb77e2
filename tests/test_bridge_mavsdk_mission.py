"""MAVSDK's mission, param and multi-vehicle use of the bridge over UDP loopback."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest
from bridge_fixtures import Sampler, first_where, mavsdk_system, running_bridge, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.mission import MissionItem, MissionPlan
from mavsdk.plugins.param import ParamError
from mavsdk.plugins.telemetry import FlightMode

from airframe.params import load_vehicle_params
from contract.geodetic import geodetic_to_ned, ned_to_geodetic
from sim_bridge.mavlink import PX4_SITL_HOME

pytestmark = pytest.mark.mavlink
ORIGIN = PX4_SITL_HOME
PARAMS = load_vehicle_params("custom_hexa")


def _item(north: float, east: float, alt_m: float, action=MissionItem.VehicleAction.NONE,
          loiter_s: float = math.nan) -> MissionItem:
    lat, lon, _ = ned_to_geodetic(ORIGIN, north, east, 0.0)
    return MissionItem(lat, lon, alt_m, 2.0, False, math.nan, math.nan,
                       MissionItem.CameraAction.NONE, loiter_s, math.nan, 1.0, math.nan,
                       math.nan, action)


def _distance_to_polyline(p: np.ndarray, pts: list[np.ndarray]) -> float:
    best = math.inf
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        ab = b - a
        t = 0.0 if not ab.any() else float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0, 1))
        best = min(best, float(np.linalg.norm(p - (a + t * ab))))
    return best


async def test_mission_four_waypoints_and_land_tracks_corridor_and_disarms():
    corners = [(12.0, 0.0), (12.0, 10.0), (0.0, 10.0), (4.0, 4.0)]
    alt = 3.0
    plan = MissionPlan([_item(n, e, alt) for n, e in corners[:-1]]
                       + [_item(*corners[-1], alt, loiter_s=1.0),
                          _item(*corners[-1], alt, MissionItem.VehicleAction.LAND)])
    with running_bridge(speed=4.0) as bridge:
        async with mavsdk_system(bridge.api_port) as (_sdk, system, _h):
            tel, act, mis = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
            await first_where(tel.subscribe_health_all_ok(), bool, 15)
            await mis.upload_mission(plan)
            downloaded = await mis.download_mission()
            assert len(downloaded.mission_items) == len(plan.mission_items)
            for got, sent in zip(downloaded.mission_items, plan.mission_items, strict=True):
                assert got.latitude_deg == pytest.approx(sent.latitude_deg, abs=1e-7)
                assert got.longitude_deg == pytest.approx(sent.longitude_deg, abs=1e-7)
                assert got.relative_altitude_m == pytest.approx(sent.relative_altitude_m)
            truth = Sampler(tel.subscribe_ground_truth())
            progress = Sampler(mis.subscribe_mission_progress())
            await act.arm()
            await mis.start_mission()
            t0 = time.monotonic()
            await first_where(tel.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, 5)
            await first_where(tel.subscribe_armed(), lambda a: not a, 90)
            finished = await mis.is_mission_finished()
            await truth.close()
            await progress.close()
    track = np.array([truth_ned(g, ORIGIN) for g in truth.since(t0)])
    assert len(track) > 100
    up = np.array([0.0, 0.0, -alt])
    path = [np.zeros(3), up] + [np.array([n, e, -alt]) for n, e in corners] + [
        np.array([*corners[-1], 0.0])]
    errors = np.array([_distance_to_polyline(p, path) for p in track])
    visited = [min(np.linalg.norm(track[:, :2] - np.array(c), axis=1)) for c in corners]
    print(f"mission: max distance from the planned track {errors.max():.2f} m, "
          f"mean {errors.mean():.2f} m; closest approach to the corners "
          f"{[round(float(v), 2) for v in visited]} m; {len(progress.samples)} progress reports")
    assert errors.max() < 5.0, f"left the 5 m corridor by {errors.max():.2f} m"
    assert max(visited) < 1.0, "every waypoint reached within its 1 m acceptance radius"
    assert np.linalg.norm(track[-1] - np.array([*corners[-1], 0.0])) < 1.0, "landed at the item"
    assert finished
    last = progress.last
    assert last.current == last.total == len(plan.mission_items)


async def test_mission_rejects_what_px4_multicopters_reject():
    """A local-frame item is refused with MAV_MISSION_UNSUPPORTED_FRAME (via mission_raw)."""
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from mavsdk.plugins.mission_raw import MissionItem as RawItem
    from mavsdk.plugins.mission_raw import MissionRawError

    with running_bridge() as bridge:
        async with mavsdk_system(bridge.api_port) as (_sdk, system, _h):
            raw = MissionRawAsync(system)
            local = RawItem(0, 1, 16, 1, 1, 0.0, 1.0, 0.0, math.nan, 10, 5, -3.0, 0)
            with pytest.raises(MissionRawError):
                await raw.upload_mission([local])
            turns = RawItem(0, 6, 18, 1, 1, 2.0, 0.0, 5.0, 0.0, 473977420, 85455940, 3.0, 0)
            with pytest.raises(MissionRawError):
                await raw.upload_mission([turns])
            assert await raw.download_mission() == []


async def test_params_list_set_read_back_and_wrong_type_refused():
    with running_bridge() as bridge:
        async with mavsdk_system(bridge.api_port) as (_sdk, system, _h):
            par = ParamAsync(system)
            all_params = await par.get_all_params()
            names = {p.name for p in all_params.float_params} | {
                p.name for p in all_params.int_params}
            assert names == set(PARAMS.names())
            ints = {p.name: p.value for p in all_params.int_params}
            floats = {p.name: p.value for p in all_params.float_params}
            # INT32 travels bytewise: the decoded values equal the file's
            assert ints["COM_DL_LOSS_T"] == PARAMS.get("COM_DL_LOSS_T") == 10
            assert ints["SYS_AUTOSTART"] == PARAMS.get("SYS_AUTOSTART")
            assert floats["MPC_XY_VEL_P_ACC"] == pytest.approx(PARAMS.get("MPC_XY_VEL_P_ACC"))
            await par.set_param_float("MPC_XY_VEL_P_ACC", 2.4)
            assert await par.get_param_float("MPC_XY_VEL_P_ACC") == pytest.approx(2.4)
            await par.set_param_int("NAV_DLL_ACT", 3)
            assert await par.get_param_int("NAV_DLL_ACT") == 3
            with pytest.raises(ParamError) as err:
                await par.set_param_int("MPC_XY_VEL_P_ACC", 3)
            assert "WRONG_TYPE" in str(err.value)
            with pytest.raises(ParamError):
                await par.set_param_float("COM_DL_LOSS_T", 12.0)
            with pytest.raises(ParamError):  # out of PX4's range 1.2..5: refused, value kept
                await par.set_param_float("MPC_XY_VEL_P_ACC", 50.0)
            assert await par.get_param_float("MPC_XY_VEL_P_ACC") == pytest.approx(2.4)
            assert await par.get_param_int("COM_DL_LOSS_T") == 10


async def test_two_instances_side_by_side_each_with_its_own_client():
    with running_bridge(speed=2.0, instance=0) as b0, running_bridge(speed=2.0, instance=1) as b1:
        async with mavsdk_system(b0.api_port) as (_s0, sys0, _h0), \
                mavsdk_system(b1.api_port) as (_s1, sys1, _h1):
            assert await sys0.get_system_id() == 1
            assert await sys1.get_system_id() == 2
            tel0, tel1 = TelemetryAsync(sys0), TelemetryAsync(sys1)
            act0, act1 = ActionAsync(sys0), ActionAsync(sys1)
            await asyncio.gather(first_where(tel0.subscribe_health_all_ok(), bool, 15),
                                 first_where(tel1.subscribe_health_all_ok(), bool, 15))
            await act0.set_takeoff_altitude(2.0)
            await act1.set_takeoff_altitude(4.0)
            await asyncio.gather(act0.arm(), act1.arm())
            await asyncio.gather(act0.takeoff(), act1.takeoff())
            await asyncio.gather(
                first_where(tel0.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30),
                first_where(tel1.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30))
            await asyncio.sleep(2.0)
            g0 = await first_where(tel0.subscribe_ground_truth(), timeout_s=3)
            g1 = await first_where(tel1.subscribe_ground_truth(), timeout_s=3)
            alt0 = -geodetic_to_ned(ORIGIN, g0.latitude_deg, g0.longitude_deg,
                                    g0.absolute_altitude_m)[2]
            alt1 = -geodetic_to_ned(ORIGIN, g1.latitude_deg, g1.longitude_deg,
                                    g1.absolute_altitude_m)[2]
            print(f"two instances: altitudes {alt0:.2f} m and {alt1:.2f} m")
            assert abs(alt0 - 2.0) < 0.3 and abs(alt1 - 4.0) < 0.3
            await act1.land()
            await first_where(tel1.subscribe_armed(), lambda a: not a, 40)
            assert await first_where(tel0.subscribe_armed(), timeout_s=3), "vehicle 0 unaffected"
            await act0.land()
            await first_where(tel0.subscribe_armed(), lambda a: not a, 40)
