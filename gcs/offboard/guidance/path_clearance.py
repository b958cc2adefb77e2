"""Clearance ahead ALONG THE PATH (pure): how far the vehicle can fly on the path before its
corridor meets a range return.

The path is sampled once every ``step_m`` of arc length (lines and arcs alike, through each
segment's ``sample``), with its cumulative arc length S. From the vehicle's place on the path
(active segment, progress) the samples of the next ``lookahead_m`` in the direction of travel
are taken, up to the next hover (the vehicle stops there anyway) or the path's end. A return
at point h blocks the path where the path first passes within ``half_width_m`` of h: the
clearance is the arc length from the vehicle's place to the first such sample (inf when no
return is within the corridor). So a wall beside a corridor (every return further than the
half width from the path) never blocks, a box on the path does, on a circle as on a line.
Horizontal geometry: the sensors are planar. Metres, local NED.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from gcs.mission.geometry import CompiledPath


class PathClearance:
    """The sampled path and the along-path clearance query (see the module docstring)."""

    def __init__(self, path: CompiledPath, step_m: float = 0.05):
        if not step_m > 0.0:
            raise ValueError(f"step_m must be > 0, got {step_m}")
        self.path = path
        self.step_m = float(step_m)
        pts: list[tuple[float, float]] = []
        arc: list[float] = []
        self.seg_start_s: list[float] = []
        self.hover_s: list[float] = []
        total = 0.0
        for seg in path.segments:
            self.seg_start_s.append(total)
            if seg.kind == "hover" or seg.length_m <= 0.0:
                self.hover_s.append(total)
                p = seg.start_point
                pts.append((p[0], p[1]))
                arc.append(total)
                continue
            n = max(1, int(math.ceil(seg.length_m / self.step_m)))
            for k in range(n + 1):
                s = seg.length_m * k / n
                p = seg.sample(s)[0]
                pts.append((p[0], p[1]))
                arc.append(total + s)
            total += seg.length_m
        self.total_m = total
        self.ne = np.array(pts, dtype=float).reshape(-1, 2)
        self.s = np.array(arc, dtype=float)

    def arc_at(self, index: int, segment_progress: float) -> float:
        """Cumulative arc length [m] of a place given as (segment, progress 0..1)."""
        seg = self.path.segments[index]
        p = min(max(float(segment_progress), 0.0), 1.0)
        return self.seg_start_s[index] + p * seg.length_m

    def window(self, s0: float, direction: float, lookahead_m: float
               ) -> tuple[np.ndarray, np.ndarray]:
        """(samples (K, 2) NE [m], their arc distance from s0 [m]) ahead in ``direction``
        (+1 forwards, -1 backwards), up to lookahead_m, the next hover or the path's end."""
        eps = 1e-6
        if direction >= 0.0:
            stop = min(s0 + lookahead_m, self.total_m)
            nxt = [h for h in self.hover_s if h > s0 + eps]
            if nxt:
                stop = min(stop, nxt[0])
            mask = (self.s >= s0 - eps) & (self.s <= stop + eps)
            return self.ne[mask], self.s[mask] - s0
        stop = max(s0 - lookahead_m, 0.0)
        prev = [h for h in self.hover_s if h < s0 - eps]
        if prev:
            stop = max(stop, prev[-1])
        mask = (self.s <= s0 + eps) & (self.s >= stop - eps)
        return self.ne[mask][::-1], (s0 - self.s[mask])[::-1]

    def clearance_m(self, hits_ne_m: Iterable[tuple[float, float]], s0: float,
                    direction: float, lookahead_m: float, half_width_m: float) -> float:
        """Arc length [m] from s0 to where the corridor of half width half_width_m first
        meets a return (inf when none does within the window)."""
        hits = np.array(list(hits_ne_m), dtype=float).reshape(-1, 2)
        if not len(hits):
            return math.inf
        ne, dist = self.window(s0, direction, lookahead_m)
        if not len(ne):
            return math.inf
        d2 = ((hits[:, None, :] - ne[None, :, :]) ** 2).sum(axis=2)
        inside = d2 < half_width_m * half_width_m
        hit_any = inside.any(axis=1)
        if not hit_any.any():
            return math.inf
        first = inside.argmax(axis=1)
        return float(dist[first[hit_any]].min())
