"""Obstacles that move on a schedule (a walker crossing a corridor, a forklift that stops in
the aisle and leaves), and the contact check for them.

A ``MovingObstacle`` is a shape (a ``Cylinder`` of given radius and height, or a ``Box`` of
given size standing on the ground) whose reference point (the cylinder's axis, the box's
centre) follows a piecewise-linear path of (t_s, north, east) waypoints in simulation time:
held at the first waypoint before it, at the last after it. ``present``: the window in which
it exists at all (a box put down at t0 and taken away at t1; None: always). ``at(t_s)``
returns the static shape at t_s (or None when absent), so the ray-caster and the collision
check see it exactly as a static obstacle. Frames: local NED metres; times [s sim].

``MovingContact`` finds contacts with them the way SimCore finds contacts with the static
ones (distance from the true position below the airframe's radius; one episode per contact;
policy "stop" asks the run to stop, "fall" disarms): SimCore checks ``world.obstacles``
inside its outer loop; the moving ones are checked by the sensor suite from the vehicle
state outside the core (sim_bridge.sensors.suite), at its update rate.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class MovingObstacle:
    """A shape moving along timed waypoints (see the module docstring).

    kind: "cylinder" | "box"; size: (radius, height) for a cylinder, (north, east, height)
    extents for a box [m]; waypoints: ((t_s, north_m, east_m), ...) in increasing time;
    present: (t_start_s, t_end_s or None) or None (always there).
    """

    name: str
    kind: str
    size: tuple[float, ...]
    waypoints: tuple[tuple[float, float, float], ...]
    present: tuple[float, float | None] | None = None
    _times: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in ("cylinder", "box"):
            raise ValueError(f"moving obstacle kind must be cylinder|box, got {self.kind!r}")
        if not self.waypoints:
            raise ValueError("a moving obstacle needs at least one waypoint")
        object.__setattr__(self, "_times", tuple(w[0] for w in self.waypoints))

    def position_ne_m(self, t_s: float) -> tuple[float, float]:
        """The reference point (north, east) [m] at t_s."""
        wp = self.waypoints
        i = bisect.bisect_right(self._times, t_s)
        if i == 0:
            return wp[0][1], wp[0][2]
        if i >= len(wp):
            return wp[-1][1], wp[-1][2]
        t0, n0, e0 = wp[i - 1]
        t1, n1, e1 = wp[i]
        k = (t_s - t0) / (t1 - t0) if t1 > t0 else 1.0
        return n0 + k * (n1 - n0), e0 + k * (e1 - e0)

    def is_present(self, t_s: float) -> bool:
        """True when the obstacle exists at t_s."""
        if self.present is None:
            return True
        t0, t1 = self.present
        return t_s >= t0 and (t1 is None or t_s < t1)

    def at(self, t_s: float) -> Any:
        """The static Cylinder / Box it is at t_s, or None when absent."""
        from sim_bridge.world import Box, Cylinder

        if not self.is_present(t_s):
            return None
        n, e = self.position_ne_m(t_s)
        if self.kind == "cylinder":
            return Cylinder((n, e), self.size[0], self.size[1], self.name)
        hn, he, h = self.size[0] / 2.0, self.size[1] / 2.0, self.size[2]
        return Box((n - hn, e - he, -h), (n + hn, e + he, 0.0), self.name)

    def distance_m(self, pos_ned_m: Sequence[float], t_s: float) -> float:
        """Distance from a point to the obstacle at t_s [m] (inf when absent)."""
        shape = self.at(t_s)
        return float("inf") if shape is None else shape.distance_m(pos_ned_m)


class MovingContact:
    """Contact episodes with a world's moving obstacles (see the module docstring)."""

    def __init__(self, obstacles: Sequence[MovingObstacle], radius_m: float, policy: str):
        self.obstacles = tuple(obstacles)
        self.radius_m = float(radius_m)
        self.policy = policy
        self.count = 0
        self.names: list[str] = []
        self._in_contact = False

    def check(self, t_s: float, pos_ned_m: Sequence[float]) -> list[str]:
        """The obstacles touched at t_s; a new episode starts when contact begins."""
        hits = [o.name for o in self.obstacles if o.distance_m(pos_ned_m, t_s) < self.radius_m]
        new = bool(hits) and not self._in_contact
        if new:
            self.count += 1
            self.names.extend(hits)
        self._in_contact = bool(hits)
        return hits if new else []

    def apply(self, core: Any) -> None:
        """Check ``core``'s true position now; on a new contact record a 'collision' SimEvent
        and apply the world's policy through the core's public interface."""
        from sim_bridge.core import SimEvent

        pos = core.snapshot()[1]
        hits = self.check(core.t_s, pos)
        if not hits:
            return
        core.events.append(SimEvent(core.t_s, "collision", (pos[0], pos[1], pos[2]),
                                    ", ".join(hits)))
        if self.policy == "stop":
            core.stop_requested = True
        else:
            core.disarm()
