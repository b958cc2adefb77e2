"""MAVSDK's offboard examples (velocity NED, position NED, attitude): one setpoint, then start.

PX4 (``offboardCheck.cpp``) accepts Offboard while the last setpoint is younger than
COM_OF_LOSS_T, so the examples' "set one setpoint, start" works without streaming first.
Each sequence asserts on the ground-truth result of what it flew.
"""

from __future__ import annotations

import asyncio
import math

from client_kit import connect, first, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import Attitude, PositionNedYaw, VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode

from airframe.spec import load_vehicle_spec

SPEED = 2.0


async def _airborne(system):
    action, telemetry = ActionAsync(system), TelemetryAsync(system)
    await first(telemetry.subscribe_health_all_ok(), bool, 20)
    await action.set_takeoff_altitude(3.0)
    await action.arm()
    await action.takeoff()
    await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30)
    await asyncio.sleep(2.0 / SPEED)
    return action, telemetry, OffboardAsync(system)


async def test_offboard_velocity_and_position_ned_examples(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry, offboard = await _airborne(system)
        await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await offboard.start()  # no streaming before: PX4 accepts a fresh setpoint
        await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5)
        p0 = await truth_ned(telemetry)
        await offboard.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(6.0 / SPEED)
        await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(3.0 / SPEED)
        p1 = await truth_ned(telemetry)
        moved = p1[0] - p0[0]
        print(f"velocity: moved {moved:.2f} m north for 1 m/s x 6 s")
        assert abs(moved - 6.0) < 0.8
        assert abs(p1[1] - p0[1]) < 0.3 and abs(p1[2] - p0[2]) < 0.3
        target = (p1[0] - 3.0, p1[1] + 4.0, -4.0)
        await offboard.set_position_ned(PositionNedYaw(*target, 90.0))
        await asyncio.sleep(10.0 / SPEED)
        p2 = await truth_ned(telemetry)
        err = math.dist(p2, target)
        print(f"position: {err:.2f} m from the setpoint after 10 s")
        assert err < 0.3  # PX4's mavsdk_tests offboard position criterion
        await offboard.stop()
        await action.land()
        await first(telemetry.subscribe_armed(), lambda a: not a, 40)


async def test_offboard_attitude_example(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry, offboard = await _airborne(system)
        hover = load_vehicle_spec("custom_hexa").hover_thrust_norm  # the example's 0.6, ours
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, hover))
        await offboard.start()
        await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5)
        await offboard.set_attitude(Attitude(10.0, 0.0, 0.0, hover))
        att = await first(telemetry.subscribe_attitude_euler(), lambda a: a.roll_deg > 9.0, 3)
        print(f"attitude: roll {att.roll_deg:.1f} deg for 10 deg")
        await asyncio.sleep(1.0 / SPEED)
        att = await first(telemetry.subscribe_attitude_euler(), timeout_s=2)
        assert abs(att.roll_deg - 10.0) < 1.5 and abs(att.pitch_deg) < 1.5
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, hover))
        await asyncio.sleep(1.0 / SPEED)
        await offboard.stop()
        await action.kill()
