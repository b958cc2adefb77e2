"""Trajectory-tracking baseline: a reference that moves along the path in time (pure).

This is the thesis's comparison controller's reference (chapter 4): the setpoint proceeds
along the path at the segment speed *whatever the vehicle does* (the reason it is unsafe
after a disturbance or an estimate jump). Hovers last their duration with zero velocity.
After each hover (and at the start, if ``ramp_at_start``) the speed ramps up with the same
C1 smoothstep over ``ramp_time_s`` as the path-following sequencer, so both methods fly the
same nominal timeline. Inside a run of travelling segments the speed steps where per-segment
speeds differ.

Frames/units: local NED metres, m/s, m/s^2; times in seconds from ``start_time_s``.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from gcs.mission.geometry import CompiledPath, SegmentGeometry
from gcs.mission.sequencer import smoothstep, smoothstep_rate


@dataclass(slots=True)
class Reference:
    """The reference at one time: pos_ned_m [m], vel_ned_m_s [m/s], acc_ned_m_s2 [m/s^2]
    (numpy arrays, shape (3,)), the segment it is on, and whether the path is finished."""

    t_s: float
    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    acc_ned_m_s2: np.ndarray
    segment_index: int
    complete: bool


def _ramp_distance(tau_s: float, ramp_s: float) -> float:
    """Distance-equivalent time E(tau) = integral of the ramp factor from 0 to tau [s]."""
    if ramp_s <= 0.0:
        return max(tau_s, 0.0)
    if tau_s <= 0.0:
        return 0.0
    if tau_s >= ramp_s:
        return tau_s - 0.5 * ramp_s
    u = tau_s / ramp_s
    return ramp_s * (u ** 3 - 0.5 * u ** 4)


def _ramp_time_for(e_s: float, ramp_s: float) -> float:
    """Inverse of :func:`_ramp_distance`: the tau at which E(tau) = e_s."""
    if ramp_s <= 0.0 or e_s <= 0.0:
        return max(e_s, 0.0)
    if e_s >= 0.5 * ramp_s:
        return e_s + 0.5 * ramp_s
    lo, hi = 0.0, ramp_s
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if _ramp_distance(mid, ramp_s) < e_s:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class _Run:
    """Travelling segments flown back to back from t_start (one ramp at its start)."""

    t_start: float
    t_end: float
    ramp_s: float
    segs: tuple[SegmentGeometry, ...]
    speeds: tuple[float, ...]
    e_starts: tuple[float, ...]  # distance-equivalent start time of each segment [s]


@dataclass(frozen=True)
class _Hold:
    t_start: float
    t_end: float
    seg: SegmentGeometry


class TimedReference:
    """Position/velocity/acceleration reference along ``path`` as a function of time.

    speed_m_s: one speed for every travelling segment [m/s] (default: each segment's own
    eta_trav); start_time_s: when the reference leaves the start [s]; ramp_time_s /
    ramp_at_start: the speed ramp after hovers / at the start [s].
    """

    def __init__(self, path: CompiledPath, speed_m_s: float | None = None,
                 start_time_s: float = 0.0, ramp_time_s: float = 2.0,
                 ramp_at_start: bool = True):
        if speed_m_s is not None and not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
            raise ValueError(f"speed_m_s must be a finite number > 0, got {speed_m_s}")
        if not (math.isfinite(ramp_time_s) and ramp_time_s >= 0.0):
            raise ValueError(f"ramp_time_s must be a finite number >= 0, got {ramp_time_s}")
        self.path = path
        self.start_time_s = float(start_time_s)
        self._items: list[_Run | _Hold] = []
        t = 0.0
        ramp_next = ramp_at_start
        run: list[tuple[SegmentGeometry, float]] = []
        for seg in (*path.segments, None):
            if seg is not None and seg.kind != "hover":
                run.append((seg, float(speed_m_s if speed_m_s is not None else seg.eta_trav)))
                continue
            if run:  # close the run of travelling segments before this hover / the end
                ramp = ramp_time_s if ramp_next else 0.0
                e_starts, e = [], 0.0
                for s, v in run:
                    e_starts.append(e)
                    e += s.length_m / v
                dur = _ramp_time_for(e, ramp)
                self._items.append(_Run(t, t + dur, ramp, tuple(s for s, _ in run),
                                        tuple(v for _, v in run), tuple(e_starts)))
                t += dur
                run = []
            if seg is not None:
                self._items.append(_Hold(t, t + seg.duration_s, seg))
                t += seg.duration_s
                ramp_next = True
        self._starts = [it.t_start for it in self._items]
        self.duration_s = t
        self.max_speed_m_s = max(
            (v for it in self._items if isinstance(it, _Run) for v in it.speeds), default=0.0
        )
        """The fastest segment speed of the reference [m/s]."""

    def segment_start_times(self) -> list[float]:
        """When the reference reaches the start of each segment [s, absolute]."""
        out = []
        for it in self._items:
            if isinstance(it, _Hold):
                out.append(self.start_time_s + it.t_start)
            else:
                out += [self.start_time_s + it.t_start + _ramp_time_for(e, it.ramp_s)
                        for e in it.e_starts]
        return out

    def at(self, t_s: float) -> Reference:
        """The reference at time t_s [s]."""
        tau = float(t_s) - self.start_time_s
        segs = self.path.segments
        if tau <= 0.0 or not self._items:
            return Reference(t_s, np.array(segs[0].start_point), np.zeros(3), np.zeros(3), 0,
                             False)
        if tau >= self.duration_s:
            return Reference(t_s, np.array(segs[-1].end_point), np.zeros(3), np.zeros(3),
                             len(segs) - 1, True)
        k = bisect.bisect_right(self._starts, tau) - 1
        item = self._items[k]
        if isinstance(item, _Hold):
            return Reference(t_s, np.array(item.seg.start_point), np.zeros(3), np.zeros(3),
                             item.seg.index, False)
        local = tau - item.t_start
        e = _ramp_distance(local, item.ramp_s)
        if item.ramp_s > 0.0 and local < item.ramp_s:
            u = local / item.ramp_s
            r, dr = smoothstep(u), smoothstep_rate(u) / item.ramp_s
        else:
            r, dr = 1.0, 0.0
        j = max(0, bisect.bisect_right(item.e_starts, e) - 1)
        seg, v = item.segs[j], item.speeds[j]
        pos, tangent, curv = seg.sample(v * (e - item.e_starts[j]))
        t_vec = np.array(tangent)
        vel = (v * r) * t_vec
        acc = (v * r) ** 2 * np.array(curv) + (v * dr) * t_vec
        return Reference(t_s, np.array(pos), vel, acc, seg.index, False)
