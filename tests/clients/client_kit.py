"""What a MAVSDK user's script does first: connect, wait for health, read positions.

``connect(url)`` is MAVSDK 4.x's documented start (a ground-station ``Mavsdk`` with one
connection and its first autopilot); ``truth_ned`` turns MAVSDK ground truth into local NED
metres around the simulator's home (PX4 SITL's Zurich origin).
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator

from contract.geodetic import geodetic_to_ned
from sim_bridge.mavlink.config import PX4_SITL_HOME


@contextlib.asynccontextmanager
async def connect(url: str, timeout_s: float = 15.0) -> AsyncIterator:
    """(mavsdk, system, handle) for the first autopilot at ``url`` (udpin://...)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        handle = await sdk.add_any_connection(url)
        system = await sdk.first_autopilot(timeout_s=timeout_s)
        assert system is not None, f"no autopilot at {url} within {timeout_s} s"
        yield sdk, system, handle
    finally:
        destroy = getattr(sdk, "destroy", None)
        if destroy is not None:
            result = destroy()
            if hasattr(result, "__await__"):
                await result


async def first(agen, predicate=lambda _v: True, timeout_s: float = 20.0):
    """First value of a MAVSDK subscription satisfying ``predicate`` (TimeoutError if none)."""

    async def scan():
        async for value in agen:
            if predicate(value):
                return value
        raise AssertionError("subscription ended")

    try:
        return await asyncio.wait_for(scan(), timeout_s)
    finally:
        with contextlib.suppress(Exception):
            await agen.aclose()


async def truth_ned(telemetry) -> tuple[float, float, float]:
    """The simulator's true position [m, local NED around PX4 SITL's home]."""
    g = await first(telemetry.subscribe_ground_truth(), timeout_s=5.0)
    return geodetic_to_ned(PX4_SITL_HOME, g.latitude_deg, g.longitude_deg,
                           g.absolute_altitude_m)


def result_name(err) -> str:
    """Name of the result a MAVSDK plugin error carries (e.g. COMMAND_DENIED)."""
    result = err.result
    return getattr(result, "name", None) or result.result.name
