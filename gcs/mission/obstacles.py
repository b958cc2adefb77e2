"""Clearance between a point and the mission's obstacles (pure; local NED metres).

Clearance is the signed distance to the obstacle's surface: positive outside, zero on the
surface, negative inside (a collision for a point vehicle). A cylinder is solid from the
ground (down = 0) up to ``height`` metres above it (down = -height).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from gcs.mission.model import BoxObstacle, CylinderObstacle


def clearance_m(obstacle: CylinderObstacle | BoxObstacle, x: Sequence[float]) -> float:
    """Signed distance [m] from point x [m, NED] to the obstacle's surface."""
    n, e, d = float(x[0]), float(x[1]), float(x[2])
    if obstacle.type == "cylinder":
        radial = math.hypot(n - obstacle.center[0], e - obstacle.center[1]) - obstacle.radius
        alt = -d
        vertical = max(alt - obstacle.height, -alt)  # > 0 above the top or below ground
        if radial <= 0.0 and vertical <= 0.0:
            return max(radial, vertical)
        return math.hypot(max(radial, 0.0), max(vertical, 0.0))
    q = [abs(p - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
         for p, lo, hi in zip((n, e, d), obstacle.min, obstacle.max, strict=True)]
    outside = math.sqrt(sum(max(v, 0.0) ** 2 for v in q))
    return outside + min(max(q), 0.0)


def min_clearance_m(obstacles: Sequence[CylinderObstacle | BoxObstacle],
                    x: Sequence[float]) -> float:
    """Smallest clearance [m] from x to any obstacle (inf when there are none)."""
    return min((clearance_m(o, x) for o in obstacles), default=math.inf)
