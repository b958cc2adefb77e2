"""Range readings from the MAVLink simulator through real MAVSDK: DISTANCE_SENSOR via the
telemetry plugin and OBSTACLE_DISTANCE via MavlinkDirect, decoded with PX4's semantics into
the same RangeScan the in-process vehicle gives."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import pytest
from bridge_fixtures import mavsdk_system, running_bridge

from gcs.offboard.range_mavsdk import MavsdkRangeReader

pytestmark = pytest.mark.mavlink

WORLD = {"obstacles": [{"type": "cylinder", "center_ne_m": [4.0, 0.0], "radius_m": 0.5,
                        "height_m": 3.0}],
         "sensors": {"rangefinder": {"noise_m": 0.0}, "scanner": {"noise_m": 0.0}}}


async def test_mavsdk_reads_both_range_messages(tmp_path):
    import asyncio

    world = tmp_path / "world.json"
    world.write_text(json.dumps(WORLD))
    snap = SimpleNamespace(t_s=0.0, pos_ned_m=(0.0, 0.0, 0.0), vel_ned_m_s=(0, 0, 0),
                           yaw_rad=0.0)
    with running_bridge("--world", str(world)) as bridge:
        async with mavsdk_system(bridge.api_port, timeout_s=30.0) as (_sdk, system, _h):
            reader = MavsdkRangeReader(system, lambda: snap)
            await reader.start()
            scans = []
            for _ in range(300):  # up to 30 s wall (a loaded machine)
                await asyncio.sleep(0.1)
                scans += reader.range_scans()
                kinds = {s.source for s in scans}
                if {"scanner", "rangefinder0"} <= kinds:
                    break
            await reader.close()
    by = {s.source: s for s in scans}
    assert {"scanner", "rangefinder0"} <= set(by), (reader.received, bridge.log_text()[-2000:])
    sc = by["scanner"]
    assert len(sc.distances_m) == 72
    assert sc.distances_m[0] == pytest.approx(3.5, abs=0.011)  # the cylinder ahead
    assert math.isinf(sc.distances_m[36])  # nothing behind: max_distance + 1
    assert sc.max_m == 10.0
    assert by["rangefinder0"].distances_m[0] == pytest.approx(3.5, abs=0.011)
