"""The range sensors and the moving-obstacle contact check of one run, sampled from a
SimCore's true state outside the core (the core's hot loop is not touched).

``SensorSuite.update(core)`` is called by every driver after it steps the core (SimVehicle
after each chunk, the MAVLink endpoint's range streams, the coefficient-planner bench): it
samples the sensors that are due against ``world.obstacles_at(t)`` (static + moving) and
runs ``MovingContact``. ``latest`` holds the newest frame per sensor.
"""

from __future__ import annotations

import math
from typing import Any

from sim_bridge.moving_obstacles import MovingContact
from sim_bridge.sensors.config import SensorsConfig
from sim_bridge.sensors.rig import RangeFrame, RangeRig


def yaw_of_q(q_wxyz: Any) -> float:
    """Heading [rad] of a (w, x, y, z) body-FRD-to-NED quaternion."""
    w, x, y, z = (float(v) for v in q_wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class SensorSuite:
    """Sensors + moving contact for ``world`` on a vehicle of ``radius_m`` (seeded)."""

    def __init__(self, world: Any, radius_m: float, seed: int = 0):
        self.world = world
        cfg = getattr(world, "sensors", None)
        self.rig = RangeRig(cfg, seed) if isinstance(cfg, SensorsConfig) else None
        moving = tuple(getattr(world, "moving_obstacles", ()))
        self.contact = (MovingContact(moving, radius_m, world.collision_policy)
                        if moving else None)
        self._last_t = -math.inf

    @property
    def active(self) -> bool:
        """True when the world has range sensors or moving obstacles."""
        return self.rig is not None or self.contact is not None

    @property
    def latest(self) -> dict[str, RangeFrame]:
        """The newest frame per sensor ({} without sensors)."""
        return self.rig.latest if self.rig is not None else {}

    @property
    def collisions(self) -> int:
        """Contact episodes with moving obstacles so far."""
        return self.contact.count if self.contact is not None else 0

    def update(self, core: Any) -> list[RangeFrame]:
        """Sample at the core's time (once per distinct time); the frames released now."""
        t = core.t_s
        if t <= self._last_t:
            return []
        self._last_t = t
        if self.contact is not None:
            self.contact.apply(core)
        if self.rig is None:
            return []
        snap = core.snapshot()
        return self.rig.update(t, snap[1], yaw_of_q(snap[3]), self.world.obstacles_at(t))
