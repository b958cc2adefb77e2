"""MAVSDK's ``do_orbit``: circle a point 8 m north at 6 m radius (PX4 DO_ORBIT, FlightTaskOrbit).

The flight mode becomes ORBIT (NAVIGATION_STATE_ORBIT, custom mode 3/1; MAVSDK reports it by
its main mode) and the vehicle flies
the circle at the radius and altitude asked, facing the centre.
"""

from __future__ import annotations

import asyncio
import math

from client_kit import connect, first, take_off_to_hold
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.action import OrbitYawBehavior
from mavsdk.plugins.telemetry import FlightMode

from contract.geodetic import ned_to_geodetic
from sim_bridge.mavlink.config import PX4_SITL_HOME

SPEED = 2.0


async def test_do_orbit_circles_the_point_at_the_radius(sim_factory):
    sim = sim_factory(speed=SPEED)
    async with connect(sim.url) as (_sdk, system, _h):
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        await take_off_to_hold(action, telemetry, 5.0)
        center = (8.0, 0.0)
        lat, lon, alt = ned_to_geodetic(PX4_SITL_HOME, *center, -5.0)
        await action.do_orbit(6.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon,
                              alt)
        # MAVSDK's FlightMode has no ORBIT: custom mode 3/1 shows as POSCTL (main mode 3)
        mode = await first(telemetry.subscribe_flight_mode(), lambda m: m != FlightMode.HOLD, 5)
        assert mode in (FlightMode.POSCTL, FlightMode.UNKNOWN), mode
        await asyncio.sleep(20.0 / SPEED)  # onto the circle
        radii, bearings, alts = [], [], []

        async def record():
            async for pv in telemetry.subscribe_position_velocity_ned():
                dn, de = pv.position.north_m - center[0], pv.position.east_m - center[1]
                radii.append(math.hypot(dn, de))
                bearings.append(math.atan2(de, dn))
                alts.append(-pv.position.down_m)
                if len(radii) >= 200:
                    return

        await asyncio.wait_for(record(), 30)
        steps = zip(bearings[:-1], bearings[1:], strict=True)
        turned = sum(math.remainder(b - a, math.tau) for a, b in steps)
        print(f"orbit: radius {min(radii):.2f}..{max(radii):.2f} m, turned {turned:.2f} rad, "
              f"altitude {min(alts):.2f}..{max(alts):.2f} m")
        assert max(abs(r - 6.0) for r in radii) < 0.5
        assert max(abs(a - 5.0) for a in alts) < 0.3
        assert turned > 0.3, "positive radius orbits clockwise (bearing increasing)"
        await action.land()
        await first(telemetry.subscribe_armed(), lambda a: not a, 40)
