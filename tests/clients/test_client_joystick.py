"""MAVSDK's manual_control example: a joystick over MAVLink flies Position mode.

PX4 accepts MANUAL_CONTROL as manual control input with COM_RC_IN_MODE=3 (our vehicle files'
value, ``mavlink_receiver.cpp``), so Position mode can be entered: throttle up climbs, stick
forward flies north (heading 0), centred sticks hold position.
"""

from __future__ import annotations

import asyncio

from client_kit import connect, first, truth_ned
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.telemetry import FlightMode

SPEED = 1.0  # the joystick stream runs on the wall clock, COM_RC_LOSS_T too


async def test_joystick_flies_position_mode(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        manual = ManualControlAsync(system)
        await first(telemetry.subscribe_health_all_ok(), bool, 20)
        sticks = {"xyzr": (0.0, 0.0, 0.5, 0.0)}

        async def stream():
            while True:
                await manual.set_manual_control_input(*sticks["xyzr"])
                await asyncio.sleep(0.05)

        streamer = asyncio.ensure_future(stream())
        try:
            await asyncio.sleep(0.5)
            await action.arm()
            await manual.start_position_control()
            await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.POSCTL, 5)
            sticks["xyzr"] = (0.0, 0.0, 1.0, 0.0)  # full throttle: climb
            await asyncio.sleep(2.0)
            sticks["xyzr"] = (0.0, 0.0, 0.5, 0.0)
            await asyncio.sleep(2.0)
            p0 = await truth_ned(telemetry)
            assert -p0[2] > 2.0, p0
            sticks["xyzr"] = (0.5, 0.0, 0.5, 0.0)  # forward
            await asyncio.sleep(2.0)
            sticks["xyzr"] = (0.0, 0.0, 0.5, 0.0)
            await asyncio.sleep(3.0)
            p1 = await truth_ned(telemetry)
            await asyncio.sleep(2.0)
            p2 = await truth_ned(telemetry)
        finally:
            streamer.cancel()
        print(f"joystick: climbed to {-p0[2]:.2f} m, forward {p1[0] - p0[0]:.2f} m, "
              f"drift while centred {abs(p2[0] - p1[0]):.2f} m")
        assert p1[0] - p0[0] > 3.0 and abs(p1[1] - p0[1]) < 1.0
        assert abs(p1[2] - p0[2]) < 0.5
        assert abs(p2[0] - p1[0]) < 0.3, "centred sticks hold position"
        # the stream stopped: "Manual control lost", the vehicle holds
        await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 5)
