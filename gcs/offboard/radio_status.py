"""RADIO_STATUS from a telemetry radio, as MAVSDK sees it: the radio is a system of its own.

A SiK radio injects RADIO_STATUS into its host's serial line as sysid 51 / compid 68, so
MAVSDK lists it as a second system; a MavlinkDirect subscription on the autopilot's system
never sees it. ``radio_status_messages`` waits for such a system (checking every
``poll_s``; a link without a radio, like SITL's UDP, simply never yields) and yields its
RADIO_STATUS messages (MAVSDK MavlinkMessage: ``fields_json`` with MAVLink's field names).
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Any

from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync

from gcs.offboard.link_budget_mavsdk import SIK_SYSTEM_ID
from gcs.offboard.mavsdk_lifetime import plugin_scope


async def radio_status_messages(mavsdk: Any, poll_s: float = 2.0) -> AsyncIterator[Any]:
    """The radio's RADIO_STATUS messages, once a radio system (sysid 51) shows up."""
    while True:
        if mavsdk is not None:
            for system in await mavsdk.get_systems():
                if await system.get_system_id() == SIK_SYSTEM_ID:
                    with plugin_scope(MavlinkDirectAsync(system)) as direct:
                        async for msg in direct.subscribe_message("RADIO_STATUS"):
                            yield msg
        await asyncio.sleep(poll_s)
