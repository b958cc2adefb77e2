"""Horizontal rays against the world's obstacles (pure geometry, no state).

A ray starts at a point (north, east, down) [m, local NED] and runs horizontally along the
unit direction (dn, de). The obstacles are ``sim_bridge.world.Cylinder`` (vertical, standing
on the ground, 0 <= altitude <= height) and ``Box`` (axis-aligned between two NED corners).
A ray at an altitude the obstacle does not reach misses it; a ray starting inside an obstacle
hits at 0. A ray origin below ground level (a vehicle resting on its gear sits a fraction of a
millimetre "down" of 0) is taken at ground level: obstacles standing on the ground are seen.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

INF = math.inf


def ray_cylinder(n: float, e: float, d: float, dn: float, de: float, cyl: Any) -> float:
    """Distance [m] along the horizontal ray to the cylinder's wall, inf when it misses."""
    alt = max(-d, 0.0)
    if alt > cyl.height_m:
        return INF
    cn, ce = cyl.center_ne_m
    fn, fe = n - cn, e - ce
    r = cyl.radius_m
    c = fn * fn + fe * fe - r * r
    if c <= 0.0:
        return 0.0
    b = fn * dn + fe * de
    if b >= 0.0:
        return INF  # pointing away
    disc = b * b - c  # direction is a unit vector: a = 1
    if disc < 0.0:
        return INF
    return -b - math.sqrt(disc)


def ray_box(n: float, e: float, d: float, dn: float, de: float, box: Any) -> float:
    """Distance [m] along the horizontal ray to the box (slab method), inf when it misses."""
    lo, hi = box.min_ned_m, box.max_ned_m
    d = min(d, 0.0)
    if d < lo[2] or d > hi[2]:
        return INF
    t0, t1 = 0.0, INF
    for p, v, a, b in ((n, dn, lo[0], hi[0]), (e, de, lo[1], hi[1])):
        if abs(v) < 1e-12:
            if p < a or p > b:
                return INF
            continue
        ta, tb = (a - p) / v, (b - p) / v
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
        if t0 > t1:
            return INF
    return t0


def cast(origin_ned_m: Sequence[float], bearing_rad: float, obstacles: Iterable[Any],
         max_m: float = INF) -> float:
    """Distance [m] to the first obstacle along the horizontal ray of bearing ``bearing_rad``
    (0 north, clockwise positive: east is pi/2); inf when nothing is hit within max_m."""
    n, e, d = float(origin_ned_m[0]), float(origin_ned_m[1]), float(origin_ned_m[2])
    dn, de = math.cos(bearing_rad), math.sin(bearing_rad)
    best = INF
    for o in obstacles:
        if hasattr(o, "radius_m"):
            r = ray_cylinder(n, e, d, dn, de, o)
        else:
            r = ray_box(n, e, d, dn, de, o)
        if r < best:
            best = r
    return best if best <= max_m else INF
