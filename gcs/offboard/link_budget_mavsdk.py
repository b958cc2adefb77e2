"""Applying a link budget to a vehicle over MAVSDK (the I/O edge of `gcs.offboard.link_budget`).

`apply_stream_plan` sends MAV_CMD_SET_MESSAGE_INTERVAL for every planned stream through
MAVSDK's MavlinkDirect plugin and returns each COMMAND_ACK result. `follow_radio_status` feeds
the ground radio's RADIO_STATUS (a SiK radio appears as its own system, sysid 51 / compid 68)
into a `TxbufBackoff`, so the GCS can slow its own uplink sends the way PX4 slows its streams.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.plugins.mavlink_direct import MavlinkDirectError, MavlinkMessage
from pymavlink.dialects.v20 import common as mavlink2

from gcs.offboard.link_budget import LinkPlan, TxbufBackoff
from gcs.offboard.mavsdk_lifetime import plugin_scope

log = logging.getLogger(__name__)

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED = 0
RADIO_INJECTED = frozenset({"RADIO_STATUS"})  # the radio sends these itself: nothing to request
SIK_SYSTEM_ID = 51
GCS_SYSTEM_ID = 245  # MAVSDK's own sysid / compid as a ground station
GCS_COMPONENT_ID = 190


@dataclass(frozen=True, slots=True)
class IntervalResult:
    """What the vehicle answered to one SET_MESSAGE_INTERVAL (result None: no ack)."""

    message: str
    interval_us: int
    result: int | None

    @property
    def accepted(self) -> bool:
        """True when the vehicle acknowledged with MAV_RESULT_ACCEPTED."""
        return self.result == MAV_RESULT_ACCEPTED


def message_id(name: str) -> int:
    """MAVLink message id of `name` (e.g. "ATTITUDE" -> 30)."""
    try:
        return int(getattr(mavlink2, f"MAVLINK_MSG_ID_{name}"))
    except AttributeError:
        raise ValueError(f"unknown MAVLink message {name!r}") from None


def _set_interval_command(target: tuple[int, int], msg_id: int, interval_us: int) -> MavlinkMessage:
    fields = {
        "target_system": target[0],
        "target_component": target[1],
        "command": MAV_CMD_SET_MESSAGE_INTERVAL,
        "confirmation": 0,
        "param1": float(msg_id),
        "param2": float(interval_us),
        "param3": 0.0,
        "param4": 0.0,
        "param5": 0.0,
        "param6": 0.0,
        "param7": 0.0,
    }
    return MavlinkMessage(
        "COMMAND_LONG", GCS_SYSTEM_ID, GCS_COMPONENT_ID, target[0], target[1], json.dumps(fields)
    )


async def apply_stream_plan(
    system, plan: LinkPlan, target_component: int = 1, attempts: int = 3
) -> list[IntervalResult]:
    """Request every planned stream rate from the vehicle `system` (a mavsdk System).

    Streams the radio injects (RADIO_STATUS) are skipped, and so is HEARTBEAT (its 1 Hz is
    fixed: PX4's set_message_interval refuses it); a rate of 0 stops a stream. Each
    command is tried up to `attempts` times (MAVSDK itself retransmits within one attempt);
    a stream that never got an ack has result None. Never raises for a lossy link.
    """
    if attempts < 1:
        raise ValueError(f"attempts must be >= 1, got {attempts}")
    with plugin_scope(MavlinkDirectAsync(system)) as direct:
        return await _set_intervals(direct, (await system.get_system_id(), target_component),
                                    plan, attempts)


async def _set_intervals(direct: MavlinkDirectAsync, target: tuple[int, int], plan: LinkPlan,
                         attempts: int) -> list[IntervalResult]:
    results = []
    for stream in plan.streams:
        if stream.message in RADIO_INJECTED or stream.message == "HEARTBEAT":
            continue
        cmd = _set_interval_command(target, message_id(stream.message), stream.interval_us)
        result = None
        for _ in range(attempts):
            try:
                ack = await direct.send_command(cmd)
            except MavlinkDirectError as exc:
                log.info("SET_MESSAGE_INTERVAL %s: %s", stream.message, exc)
                continue
            if ack is not None and ack.fields_json:
                result = json.loads(ack.fields_json).get("result")
                break
        if result != MAV_RESULT_ACCEPTED:
            log.warning("SET_MESSAGE_INTERVAL %s -> result %s", stream.message, result)
        results.append(IntervalResult(stream.message, stream.interval_us, result))
    return results


async def radio_system(mavsdk, timeout_s: float = 5.0):
    """The SiK radio as MAVSDK sees it (sysid 51), or None if none reported within timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        for system in await mavsdk.get_systems():
            if await system.get_system_id() == SIK_SYSTEM_ID:
                return system
        if time.monotonic() >= deadline:
            return None
        await asyncio.sleep(0.1)


async def follow_radio_status(
    radio,
    backoff: TxbufBackoff,
    clock: Callable[[], float] = time.monotonic,
    on_status: Callable[[dict], None] | None = None,
) -> None:
    """Feed each RADIO_STATUS of `radio` (from `radio_system`) into `backoff`; runs until
    cancelled. on_status gets the decoded fields (rssi, remrssi, txbuf, noise, ...)."""
    with plugin_scope(MavlinkDirectAsync(radio)) as direct:
        async for msg in direct.subscribe_message("RADIO_STATUS"):
            fields = json.loads(msg.fields_json)
            backoff.on_radio_status(int(fields["txbuf"]), clock())
            if on_status is not None:
                on_status(fields)
