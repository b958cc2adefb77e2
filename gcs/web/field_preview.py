"""The quiver preview: velocity vectors on a horizontal grid from the batch field evaluator.

At each grid point the vector is the field of the nearest segment (ties go to mission
order) unless one segment is asked for. The grid is at one altitude: the given down, or the
down of the path point nearest the window centre. Pure numpy over gcs.mission.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.mission.field import field_batch
from gcs.mission.geometry import CompiledPath


class GridTooLarge(ValueError):
    """The requested grid has more points than allowed."""


@dataclass(frozen=True)
class QuiverGrid:
    """Grid positions [m, NED] (N, 3), velocities [m/s] (N, 3), segment index per point."""

    points: np.ndarray
    velocities: np.ndarray
    segment: np.ndarray
    down_m: float


def axis_count(lo_m: float, hi_m: float, spacing_m: float) -> int:
    """How many grid coordinates grid_axis gives (computed before any array is built)."""
    if hi_m < lo_m:
        lo_m, hi_m = hi_m, lo_m
    start = np.ceil(lo_m / spacing_m) * spacing_m
    return max(int(np.floor((hi_m - start) / spacing_m + 1e-9)) + 1, 0)


def grid_axis(lo_m: float, hi_m: float, spacing_m: float) -> np.ndarray:
    """Grid coordinates from lo to hi [m], aligned to multiples of spacing (stable on pan)."""
    count = axis_count(lo_m, hi_m, spacing_m)
    start = np.ceil(min(lo_m, hi_m) / spacing_m) * spacing_m
    return start + spacing_m * np.arange(count)


def quiver(
    path: CompiledPath,
    north_range_m: tuple[float, float],
    east_range_m: tuple[float, float],
    spacing_m: float,
    down_m: float | None = None,
    segment: int | None = None,
    max_points: int = 4096,
) -> QuiverGrid:
    """Evaluate the field on the grid (see the module docstring). Raises GridTooLarge or
    IndexError (segment out of range) with a message saying the limit."""
    n_north = axis_count(*north_range_m, spacing_m)
    n_east = axis_count(*east_range_m, spacing_m)
    n_points = n_north * n_east
    if n_points > max_points:
        raise GridTooLarge(
            f"{n_north} x {n_east} = {n_points} points; at most {max_points}: "
            "use a larger spacing_m or a smaller window"
        )
    north = grid_axis(*north_range_m, spacing_m)
    east = grid_axis(*east_range_m, spacing_m)
    if segment is not None and not 0 <= segment < len(path):
        raise IndexError(f"segment {segment} does not exist (the path has {len(path)})")
    if down_m is None:
        centre = np.array([np.mean(north_range_m), np.mean(east_range_m), 0.0])
        poly = path.polyline(step_m=0.1)
        horiz = np.hypot(poly[:, 0] - centre[0], poly[:, 1] - centre[1])
        down_m = float(poly[int(np.argmin(horiz)), 2])
    nn, ee = np.meshgrid(north, east, indexing="ij")
    pts = np.column_stack([nn.ravel(), ee.ravel(), np.full(nn.size, down_m)])
    vel = np.zeros_like(pts)
    if pts.shape[0] == 0:
        return QuiverGrid(pts, vel, np.zeros(0, dtype=int), down_m)
    if segment is not None:
        owner = np.full(pts.shape[0], segment, dtype=int)
    else:
        dists = np.stack([s.closest_batch(pts).distance_m for s in path.segments])
        # argmin returns the first minimum: ties go to mission order.
        owner = np.argmin(dists, axis=0)
    for i in np.unique(owner):
        mask = owner == i
        vel[mask] = field_batch(path.segments[int(i)], pts[mask])
    return QuiverGrid(pts, vel, owner, down_m)
