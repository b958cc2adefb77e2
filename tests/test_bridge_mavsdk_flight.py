"""The real MAVSDK client flies the bridge over UDP loopback: takeoff/hold/land and offboard.

Pass criteria follow PX4's test/mavsdk_tests where they exist (takeoff altitude within 0.3 m of
ground truth, offboard position within 0.3 m in 10 s); the rest are the issue's numbers.
Timing-sensitive checks run the bridge at --speed 1. The flights sleep wall-clock seconds and
judge what the vehicle did meanwhile, so they are the MAVSDK wire set of marker ``realtime``
(make test's serial pass); the arming refusals assert no time and run in the parallel pass.
"""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest
from bridge_fixtures import MavPeer, Sampler, first_where, mavsdk_system, running_bridge, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import (
    ActuatorControl,
    ActuatorControlGroup,
    AttitudeRate,
    OffboardError,
    PositionNedYaw,
    VelocityNedYaw,
)
from mavsdk.plugins.telemetry import FlightMode, LandedState

from airframe.params import load_vehicle_params
from airframe.spec import load_vehicle_spec
from contract.modes import FlightMode as Px4Mode
from sim_bridge.mavlink import PX4_SITL_HOME, mavlink

pytestmark = pytest.mark.mavlink
ORIGIN = PX4_SITL_HOME
PARAMS = load_vehicle_params("custom_hexa")


async def _ready_and_airborne(system, alt_m: float = 2.5) -> tuple[TelemetryAsync, ActionAsync]:
    tel, act = TelemetryAsync(system), ActionAsync(system)
    await first_where(tel.subscribe_health_all_ok(), bool, 15)
    await act.set_takeoff_altitude(alt_m)
    await act.arm()
    await act.takeoff()
    await first_where(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30)
    return tel, act


def _result_name(err) -> str:
    """Name of the result a MAVSDK plugin error carries (e.g. COMMAND_DENIED)."""
    result = err.result
    return getattr(result, "name", None) or result.result.name


def _mean_truth(sampler: Sampler, t0: float) -> np.ndarray:
    pts = [truth_ned(g, ORIGIN) for g in sampler.since(t0)]
    assert pts, "no ground truth samples"
    return np.mean(np.array(pts), axis=0)


@pytest.mark.realtime
async def test_takeoff_hold_land_with_ground_truth():
    with running_bridge() as bridge:
        async with mavsdk_system(bridge.api_port) as (_sdk, system, _h):
            tel, act = TelemetryAsync(system), ActionAsync(system)
            assert await first_where(tel.subscribe_health_all_ok(), bool, 15)
            health = await first_where(tel.subscribe_health(), timeout_s=5)
            assert health.is_armable and health.is_home_position_ok
            assert health.is_global_position_ok and health.is_local_position_ok
            truth = Sampler(tel.subscribe_ground_truth())
            await act.set_takeoff_altitude(2.5)
            assert await act.get_takeoff_altitude() == pytest.approx(2.5)
            t_arm = time.monotonic()
            await act.arm()
            await act.takeoff()
            await first_where(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30)
            t_hold = time.monotonic()
            # PX4 mavsdk_tests: takeoff within 90 s; here the climb takes a few seconds
            assert t_hold - t_arm < 20
            await asyncio.sleep(4.0)
            alt_m = -_mean_truth(truth, time.monotonic() - 1.0)[2]
            print(f"takeoff: hold altitude {alt_m:.3f} m (truth), {t_hold - t_arm:.1f} s")
            assert abs(alt_m - 2.5) < 0.3, f"hold altitude {alt_m:.2f} m (truth)"
            # Hold: an explicit hold keeps the position within 0.3 m for 3 s
            p0 = _mean_truth(truth, time.monotonic() - 0.5)
            await act.hold()
            await asyncio.sleep(3.0)
            drift = np.linalg.norm(_mean_truth(truth, time.monotonic() - 0.5) - p0)
            print(f"hold drift {drift:.3f} m")
            assert drift < 0.3, f"drifted {drift:.2f} m in Hold"
            t_land = time.monotonic()
            await act.land()
            await first_where(tel.subscribe_armed(), lambda a: not a, 60)
            landed = await first_where(tel.subscribe_landed_state(), timeout_s=5)
            assert landed == LandedState.ON_GROUND
            end = _mean_truth(truth, time.monotonic() - 0.3)
            assert abs(end[2]) < 0.1, f"not on the ground: {end}"
            assert math.hypot(end[0], end[1]) < 2.0, "PX4 criterion: land within 2 m of home"
            assert time.monotonic() - t_land < 30
            await truth.close()


async def test_arming_denied_in_air_disarm_and_takeoff_when_disarmed_are_denied():
    """PX4 refuses a takeoff while disarmed and a plain disarm in the air (both DENIED)."""
    from mavsdk.plugins.action import ActionError

    with running_bridge() as bridge:
        async with mavsdk_system(bridge.api_port) as (_sdk, system, _h):
            tel, act = TelemetryAsync(system), ActionAsync(system)
            await first_where(tel.subscribe_health_all_ok(), bool, 15)
            with pytest.raises(ActionError) as err:
                await act.takeoff()
            assert _result_name(err.value) == "COMMAND_DENIED"
            await act.arm()
            await act.takeoff()
            await first_where(tel.subscribe_in_air(), bool, 20)
            with pytest.raises(ActionError) as err:
                await act.disarm()
            assert _result_name(err.value) == "COMMAND_DENIED"
            assert await first_where(tel.subscribe_armed(), timeout_s=3)
            await act.kill()
            assert not await first_where(tel.subscribe_armed(), lambda a: not a, 5)


@pytest.mark.realtime
async def test_offboard_velocity_one_setpoint_entry_distance_and_setpoint_loss_failsafe():
    loss_t = float(PARAMS.get("COM_OF_LOSS_T"))
    assert int(PARAMS.get("COM_OBL_RC_ACT")) == 5  # Hold
    with running_bridge() as bridge:
        observer = MavPeer(bridge.gcs_port)
        try:
            assert observer.wait_for("HEARTBEAT", 5) is not None
            observer.heartbeat()
            async with mavsdk_system(bridge.api_port) as (sdk, system, handle):
                tel, _act = await _ready_and_airborne(system)
                off = OffboardAsync(system)
                truth = Sampler(tel.subscribe_ground_truth())
                # 1. no setpoint at all: MAVSDK refuses on its side
                with pytest.raises(OffboardError) as err:
                    await off.start()
                assert _result_name(err.value) == "NO_SETPOINT_SET"
                # 2. one setpoint then start, as MAVSDK's examples do: PX4 accepts it
                #    (offboardCheck.cpp: a setpoint younger than COM_OF_LOSS_T is enough)
                await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
                await off.start()
                await first_where(tel.subscribe_flight_mode(),
                                  lambda m: m == FlightMode.OFFBOARD, 5)
                await asyncio.sleep(1.0)
                p0 = _mean_truth(truth, time.monotonic() - 0.3)
                await off.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
                await asyncio.sleep(5.0)
                await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
                await asyncio.sleep(3.0)
                p1 = _mean_truth(truth, time.monotonic() - 0.3)
                moved = p1 - p0
                print(f"offboard velocity: moved {moved.round(3)} m")
                assert abs(moved[0] - 5.0) <= 0.5, f"moved {moved} m for 1 m/s x 5 s"
                assert abs(moved[1]) < 0.3 and abs(moved[2]) < 0.3
                await truth.close()
                # 4. cut the link (MAVSDK would otherwise keep re-sending the last setpoint).
                # The observer's socket went unread through the flight: empty it first, and
                # watch before MAVSDK's teardown, or the STATUSTEXT waits behind (or is
                # dropped from) a full receive buffer and is timed by when it was read
                observer.heartbeat()
                observer.drain()
                await sdk.remove_connection(handle)
                t_cut = time.monotonic()
                fs = None
                while time.monotonic() - t_cut < loss_t + 3.0:
                    observer.heartbeat()
                    for m in observer.recv(0.05):
                        if m.get_type() == "STATUSTEXT" and "offboard setpoints lost" in m.text:
                            fs = time.monotonic()
                    if fs is not None:
                        break
            assert fs is not None, "no offboard-loss failsafe"
            print(f"offboard loss failsafe {fs - t_cut:.3f} s after the cut (limit {loss_t} s)")
            assert fs - t_cut <= loss_t + 0.5, f"failsafe after {fs - t_cut:.2f} s"
            hb = observer.wait_for("HEARTBEAT", 3, lambda m: m.get_srcComponent() == 1)
            assert Px4Mode.from_custom_mode(hb.custom_mode) is Px4Mode.HOLD
            assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        finally:
            observer.close()


@pytest.mark.realtime
async def test_offboard_attitude_rate_position_and_thrust_torque_fly_as_commanded():
    hover = load_vehicle_spec("custom_hexa").hover_thrust_norm
    with running_bridge() as bridge:
        async with mavsdk_system(bridge.api_port) as (_sdk, system, _h):
            tel, _act = await _ready_and_airborne(system, 3.0)
            off = OffboardAsync(system)
            par = ParamAsync(system)
            rates = Sampler(tel.subscribe_attitude_angular_velocity_body())
            truth = Sampler(tel.subscribe_ground_truth())
            here = truth_ned(await first_where(tel.subscribe_ground_truth(), timeout_s=3), ORIGIN)
            await off.set_position_ned(PositionNedYaw(here[0], here[1], here[2], 0.0))
            await asyncio.sleep(1.3)
            await off.start()
            await asyncio.sleep(1.0)
            # attitude rate: 45 deg/s yaw at hover thrust for 2 s
            await off.set_attitude_rate(AttitudeRate(0.0, 0.0, 45.0, hover))
            await asyncio.sleep(0.7)
            t0 = time.monotonic()
            await asyncio.sleep(1.3)
            yaw_rates = [math.degrees(r.yaw_rad_s) for r in rates.since(t0)]
            roll_rates = [math.degrees(r.roll_rad_s) for r in rates.since(t0)]
            print(f"yaw rate {np.mean(yaw_rates):.2f} deg/s for 45, max |roll rate| "
                  f"{max(abs(r) for r in roll_rates):.2f}")
            assert abs(np.mean(yaw_rates) - 45.0) < 4.5, f"yaw rate {np.mean(yaw_rates):.1f}"
            assert max(abs(r) for r in roll_rates) < 5.0
            # position setpoint with a lowered speed limit: the limit set over MAVLink applies
            await par.set_param_float("MPC_XY_VEL_MAX", 1.0)
            target = (here[0] + 4.0, here[1] + 2.0, here[2] - 0.5)
            await off.set_position_ned(PositionNedYaw(*target, 90.0))
            t_pos = time.monotonic()
            reached = None
            while time.monotonic() - t_pos < 12.0:
                await asyncio.sleep(0.2)
                p = truth_ned(truth.last, ORIGIN)
                if math.dist(p, target) < 0.3:
                    reached = time.monotonic() - t_pos
                    break
            assert reached is not None and reached < 10.0, "PX4: reached within 0.3 m in 10 s"
            track = [(g.timestamp_us * 1e-6, truth_ned(g, ORIGIN)) for g in truth.since(t_pos)]
            speeds = [math.hypot(b[1][0] - a[1][0], b[1][1] - a[1][1]) / (b[0] - a[0])
                      for a, b in zip(track[::5], track[5::5], strict=False) if b[0] > a[0]]
            print(f"position reached in {reached:.2f} s, max speed {max(speeds):.3f} m/s")
            assert max(speeds) < 1.1, f"MPC_XY_VEL_MAX 1.0 m/s, flew {max(speeds):.2f} m/s"
            att = await first_where(tel.subscribe_attitude_euler(), timeout_s=3)
            assert abs(((att.yaw_deg - 90.0) + 180) % 360 - 180) < 5.0
            # thrust + torque: zero torque, thrust above hover -> climbs, stays level
            z0 = truth_ned(truth.last, ORIGIN)[2]
            group = ActuatorControlGroup([0.0, 0.0, 0.0, min(1.0, hover * 1.15)] + [0.0] * 4)
            await off.set_actuator_control(ActuatorControl([group]))
            await asyncio.sleep(1.0)
            z1 = truth_ned(truth.last, ORIGIN)[2]
            att = await first_where(tel.subscribe_attitude_euler(), timeout_s=3)
            print(f"thrust+torque: climbed {z0 - z1:.2f} m in 1 s, roll {att.roll_deg:.1f} "
                  f"pitch {att.pitch_deg:.1f} deg")
            assert z1 < z0 - 0.2, f"did not climb on thrust above hover ({z0:.2f} -> {z1:.2f})"
            assert abs(att.roll_deg) < 10 and abs(att.pitch_deg) < 10
            await off.set_position_ned(PositionNedYaw(*target, 90.0))
            await asyncio.sleep(0.5)
            await rates.close()
            await truth.close()
