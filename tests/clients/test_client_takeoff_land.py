"""MAVSDK's takeoff_and_land example, twice in one simulator session.

PX4 behaviour checked: the landed disarm comes COM_DISARM_LAND (2 s) after the land detector
(commander auto-disarm); a re-arm after a landing is not undone ("Disarmed after landing"
within ms was our old bug); the second flight climbs to the takeoff altitude again.
"""

from __future__ import annotations

import asyncio
import time

from client_kit import connect, first, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

SPEED = 2.0


async def _fly_once(action, telemetry, texts: list[tuple[float, str]]) -> tuple[float, float]:
    """Arm, take off to 2.5 m, land; returns (peak altitude [m], landed->disarm [sim s])."""
    await first(telemetry.subscribe_health_all_ok(), bool, 20)
    await action.arm()
    await action.takeoff()
    await first(telemetry.subscribe_in_air(), bool, 20)
    await asyncio.sleep(8.0 / SPEED)
    peak = -(await truth_ned(telemetry))[2]
    await action.land()
    await first(telemetry.subscribe_in_air(), lambda a: not a, 40)
    t_landed = time.monotonic()
    await first(telemetry.subscribe_armed(), lambda a: not a, 20)
    return peak, (time.monotonic() - t_landed) * SPEED


async def test_fly_land_rearm_and_fly_again_in_one_session(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        await action.set_takeoff_altitude(2.5)
        texts: list[tuple[float, str]] = []

        async def collect():
            async for st in telemetry.subscribe_status_text():
                texts.append((time.monotonic(), st.text))

        collector = asyncio.ensure_future(collect())
        try:
            peak1, disarm_delay = await _fly_once(action, telemetry, texts)
            # second flight: the re-arm must hold, and the vehicle must fly again
            await asyncio.sleep(0.5)
            t_rearm = time.monotonic()
            await action.arm()
            await asyncio.sleep(1.0 / SPEED)
            assert await first(telemetry.subscribe_armed(), timeout_s=3), "re-arm undone"
            assert not any(t >= t_rearm and "Disarmed" in s for t, s in texts), texts
            await action.disarm()
            peak2, _ = await _fly_once(action, telemetry, texts)
        finally:
            collector.cancel()
    print(f"peaks {peak1:.2f} / {peak2:.2f} m; landed->disarm {disarm_delay:.2f} sim s")
    assert abs(peak1 - 2.5) < 0.3 and abs(peak2 - 2.5) < 0.3
    # COM_DISARM_LAND = 2 s after landing detected (MAVSDK's in_air lags by a telemetry period)
    assert 1.5 <= disarm_delay <= 3.0
