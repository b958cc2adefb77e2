"""SimCore contract smoke test: arm, take off, hover, land and disarm (custom hexa)."""

from __future__ import annotations

import numpy as np

from sim_bridge.control.flight_tasks import Land, Takeoff
from sim_bridge.core import SimCore


def test_takeoff_hover_land_disarm():
    core = SimCore("custom_hexa")
    assert core.landed and not core.armed
    core.arm()
    core.set_task(Takeoff(alt_m=1.5))
    core.step(int(6 * core.physics_hz))
    assert core.task.done
    assert abs(core.truth.pos_ned_m[2] + 1.5) < 0.1
    assert not core.landed
    core.set_task(Land())
    for _ in range(30):
        core.step(int(core.physics_hz))
        if not core.armed:
            break
    assert not core.armed, "Land must end disarmed"
    assert core.landed and core.on_ground
    kinds = [e.kind for e in core.drain_events()]
    assert kinds == ["armed", "takeoff", "landed", "disarmed"]
    assert np.all(core.rotor_thrusts_n < 0.5)
