"""MAVSDK's failure-injection example: GPS off in a hover (PX4 SITL's failure injection).

SYS_FAILURE_EN = 0 (PX4's default) refuses injections; enabled, GPS off makes the GPS
unhealthy at once (SYS_STATUS) and the position estimate invalid EKF2_NOAID_TOUT (5 s) later,
and PX4's position-loss failsafe lands the vehicle.
"""

from __future__ import annotations

import asyncio
import time

import pytest
from client_kit import connect, first, result_name
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.failure import FailureError, FailureType, FailureUnit
from mavsdk.plugins.telemetry import FlightMode

SPEED = 1.0  # measures a 5 s timeout on the simulation clock against the wall clock


async def test_gps_off_in_hover_runs_the_position_loss_failsafe(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        failure, param = FailureAsync(system), ParamAsync(system)
        await first(telemetry.subscribe_health_all_ok(), bool, 20)
        with pytest.raises(FailureError) as err:
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        print(f"disabled: {result_name(err.value)}")
        assert result_name(err.value) in ("DISABLED", "DENIED")
        await param.set_param_int("SYS_FAILURE_EN", 1)
        await asyncio.sleep(0.5)
        failure = FailureAsync(system)  # MAVSDK reads SYS_FAILURE_EN when the plugin starts
        await action.set_takeoff_altitude(4.0)
        await action.arm()
        await action.takeoff()
        await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 30)
        await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        t0 = time.monotonic()
        health = await first(telemetry.subscribe_health(),
                             lambda h: not h.is_global_position_ok, 5)
        t_unhealthy = time.monotonic() - t0
        mode = await first(telemetry.subscribe_flight_mode(),
                           lambda m: m == FlightMode.LAND, 10)
        t_failsafe = time.monotonic() - t0
        print(f"GPS unhealthy after {t_unhealthy:.1f} s, position-loss failsafe ({mode}) "
              f"after {t_failsafe:.1f} s")
        assert not health.is_global_position_ok and t_unhealthy < 2.5
        assert 4.5 <= t_failsafe <= 7.5, t_failsafe  # EKF2_NOAID_TOUT 5 s, 1 Hz telemetry
        await first(telemetry.subscribe_armed(), lambda a: not a, 60)
        await asyncio.sleep(0)
