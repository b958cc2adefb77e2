"""MAVSDK's goto example: take off, ``goto_location`` 20 m north, land.

PX4 (FlightTaskAuto): a reposition without a speed flies at MPC_XY_CRUISE (3.0 m/s on the
hexa), not at MPC_XY_VEL_MAX (5.0); the vehicle arrives and holds the point.
"""

from __future__ import annotations

import asyncio
import math
import statistics

from client_kit import connect, first, take_off_to_hold, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from airframe.params import load_vehicle_params
from contract.geodetic import ned_to_geodetic
from sim_bridge.mavlink.config import PX4_SITL_HOME

SPEED = 2.0


async def test_goto_location_flies_at_mpc_xy_cruise_and_holds_the_point(sim_factory):
    cruise = float(load_vehicle_params("custom_hexa").get("MPC_XY_CRUISE"))
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        await take_off_to_hold(action, telemetry, 5.0)
        await asyncio.sleep(2.0 / SPEED)
        target = (20.0, 0.0, -5.0)
        lat, lon, alt = ned_to_geodetic(PX4_SITL_HOME, *target)
        await action.goto_location(lat, lon, alt, float("nan"))
        speeds: list[float] = []

        async def record():
            async for pv in telemetry.subscribe_position_velocity_ned():
                v = math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s)
                if 6.0 < pv.position.north_m < 14.0:  # mid-leg, away from the ramps
                    speeds.append(v)
                if pv.position.north_m >= 14.0:
                    return

        await asyncio.wait_for(record(), 30)
        await asyncio.sleep(8.0 / SPEED)
        here = await truth_ned(telemetry)
        mid = statistics.median(speeds)
        print(f"goto: median mid-leg speed {mid:.2f} m/s (MPC_XY_CRUISE {cruise}), "
              f"{math.dist(here, target):.2f} m from the target")
        assert abs(mid - cruise) < 0.3
        assert math.dist(here, target) < 0.5
        await action.land()
        await first(telemetry.subscribe_armed(), lambda a: not a, 40)
