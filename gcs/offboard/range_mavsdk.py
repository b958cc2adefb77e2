"""Range readings over MAVSDK: DISTANCE_SENSOR through MAVSDK's telemetry plugin
(``subscribe_distance_sensor``: MAVSDK 4 gives metres and the orientation as Euler angles)
and OBSTACLE_DISTANCE, which MAVSDK has no plugin for, through MavlinkDirect (the raw
fields). Both become ``RangeScan`` values (gcs.offboard.guidance.range_scan, PX4's
semantics), stamped with the vehicle's pose from ``snapshot()`` at receipt, for the
coefficient planner's range source ``range_scans()``.

    reader = MavsdkRangeReader(system, vehicle.snapshot)
    await reader.start()
    runner.controls.enable_travel_planner(config, reader.range_scans)
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
from collections import deque
from collections.abc import Callable
from typing import Any

from gcs.offboard.guidance.range_scan import (
    RangeScan,
    scan_from_distance_sensor,
    scan_from_obstacle_distance,
)
from gcs.offboard.mavsdk_lifetime import destroy_plugins

log = logging.getLogger(__name__)


def distance_sensor_fields(ds: Any) -> dict[str, Any] | None:
    """MAVSDK's DistanceSensor (metres, Euler orientation) as DISTANCE_SENSOR field values
    (cm; orientation MAV_SENSOR_ROTATION_NONE..YAW_315 from the yaw), None for a beam that is
    not horizontal (pitched up or down) or without a reading."""
    cur, lo, hi = ds.current_distance_m, ds.minimum_distance_m, ds.maximum_distance_m
    if not all(math.isfinite(x) for x in (cur, lo, hi)):
        return None
    ori = ds.orientation
    pitch = float(getattr(ori, "pitch_deg", 0.0) or 0.0)
    if abs(pitch) > 1.0:
        return None
    yaw = float(getattr(ori, "yaw_deg", 0.0) or 0.0) % 360.0
    return {"current_distance": int(round(cur * 100.0)), "min_distance": int(round(lo * 100.0)),
            "max_distance": int(round(hi * 100.0)), "orientation": int(round(yaw / 45.0)) % 8,
            "signal_quality": 0, "id": 0}


class MavsdkRangeReader:
    """Subscribes to the range messages of one MAVSDK system (see the module docstring)."""

    def __init__(self, system: Any, snapshot: Callable[[], Any], maxlen: int = 64):
        self.system = system
        self.snapshot = snapshot
        self._scans: deque[RangeScan] = deque(maxlen=maxlen)
        self._tasks: list[asyncio.Task] = []
        self._plugins: tuple[Any, ...] = ()
        self.received = {"DISTANCE_SENSOR": 0, "OBSTACLE_DISTANCE": 0}

    async def start(self) -> None:
        """Start the two subscriptions (tasks on the running event loop)."""
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

        tel = TelemetryAsync(self.system)
        direct = MavlinkDirectAsync(self.system)
        self._plugins = (tel, direct)
        self._tasks = [
            asyncio.create_task(self._pump(tel.subscribe_distance_sensor, self._on_distance)),
            asyncio.create_task(self._pump(lambda: direct.subscribe_message("OBSTACLE_DISTANCE"),
                                           self._on_obstacle)),
        ]

    async def close(self) -> None:
        """Stop the subscriptions and destroy the two plugins (on this, the loop's thread:
        gcs.offboard.mavsdk_lifetime)."""
        for t in self._tasks:
            t.cancel()
        for t in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        self._tasks = []
        plugins, self._plugins = self._plugins, ()
        destroy_plugins(*plugins)

    async def _pump(self, gen: Callable[[], Any], handler: Callable[[Any], None]) -> None:
        async for item in gen():
            try:
                handler(item)
            except Exception:  # a bad sample must not end the subscription
                log.exception("range reading: could not handle %r", item)

    def _pose(self) -> tuple[float, float, tuple[float, float, float], float] | None:
        snap = self.snapshot()
        if snap.pos_ned_m is None:
            return None
        vel = snap.vel_ned_m_s or (0.0, 0.0, 0.0)
        return (snap.t_s, float(snap.yaw_rad or 0.0), tuple(snap.pos_ned_m),
                math.hypot(vel[0], vel[1]))

    def _on_distance(self, ds: Any) -> None:
        self.received["DISTANCE_SENSOR"] += 1
        fields, pose = distance_sensor_fields(ds), self._pose()
        if fields is None or pose is None:
            return
        scan = scan_from_distance_sensor(fields, pose[0], pose[1], pose[2], pose[3])
        if scan is not None:
            self._scans.append(scan)

    def _on_obstacle(self, msg: Any) -> None:
        self.received["OBSTACLE_DISTANCE"] += 1
        pose = self._pose()
        if pose is None:
            return
        fields = json.loads(msg.fields_json)
        scan = scan_from_obstacle_distance(fields, pose[0], pose[1], pose[2], pose[3])
        if scan is not None:
            self._scans.append(scan)

    def range_scans(self) -> list[RangeScan]:
        """The scans received since the last call (the planner's RangeSource)."""
        out = list(self._scans)
        self._scans.clear()
        return out
