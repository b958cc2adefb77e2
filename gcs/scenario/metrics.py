"""Figures of one scenario run and the check of its expectations (pure: numpy + geometry).

Cross-track error here is always against TRUTH: the distance from the true position to the
desired path (minimum over all segments). The metrics window runs from the release at
``start_s`` to the end of the run (the finish hover included, the transit to the path start
and the wait there excluded). The disturbance window [a, b] (wind, estimate offsets, sensor
faults, scheduled commands; or the scenario's explicit ``disturbance``) anchors recovery:

* reconverge_s: from b (or the release, if later) to the first time from which the
  cross-track error stays below the threshold (0.1 m) for ``settle_s`` seconds; None if never;
* xte_max_after_recovery_m: the largest cross-track error once settled (from that time +
  ``settle_s`` to the end; None if the run ends before);
* max_deviation_m: the largest cross-track error from a on (how far the disturbance pushed);
* max_reference_gap_m: the largest distance between the vehicle and the point its controller
  steered to (trajectory setpoint, or path-following reference point x*);
* min_clearance_m: the smallest distance from the vehicle's collision sphere to an obstacle
  over the whole recorded flight (negative: inside); collisions come from the simulator;
* max_altitude_error_m: the largest vertical distance between the vehicle (truth) and its
  closest point on the path, in the metrics window; max_altitude_m: the highest altitude
  (up, above home) over the whole recorded flight;
* fence_breaches: how many times the vehicle (truth) left the mission's geofence over the
  whole recorded flight (above max_altitude_m, beyond max_horizontal_m from home, outside the
  polygon; below min_altitude_m only in the metrics window, take-off and landing cross it),
  with fence_breach_max_m (how far beyond, [m]) and fence_breach_first (time and kind). A
  breach fails the run unless the scenario expects one (an expectation on fence_breaches).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs.mission.geometry import CompiledPath
from gcs.scenario.model import Expectation
from gcs.scenario.trace import Trace


def path_distance_m(path: CompiledPath, points_ned_m: np.ndarray) -> np.ndarray:
    """Distance [m] from each point (N, 3) to the path (min over segments); NaN rows stay NaN."""
    pts = np.asarray(points_ned_m, dtype=float).reshape(-1, 3)
    out = np.full(len(pts), np.nan)
    ok = np.all(np.isfinite(pts), axis=1)
    if not ok.any():
        return out
    d = np.full(int(ok.sum()), np.inf)
    for seg in path.segments:
        d = np.minimum(d, seg.closest_batch(pts[ok]).distance_m)
    out[ok] = d
    return out


def along_track_m(path: CompiledPath, points_ned_m: np.ndarray, segments: np.ndarray
                  ) -> np.ndarray:
    """Arc length [m] along the path of each point's closest point on its active segment
    (segments before it counted whole; circles on their first lap); NaN where unknown."""
    pts = np.asarray(points_ned_m, dtype=float).reshape(-1, 3)
    seg_idx = np.asarray(segments, dtype=int)
    out = np.full(len(pts), np.nan)
    cum = np.concatenate([[0.0], np.cumsum([s.length_m for s in path.segments])])
    for i, seg in enumerate(path.segments):
        rows = (seg_idx == i) & np.all(np.isfinite(pts), axis=1)
        if rows.any():
            out[rows] = cum[i] + seg.closest_batch(pts[rows]).along_m
    return out


def clearance_m(obstacles: Sequence[Any], points_ned_m: np.ndarray, radius_m: float
                ) -> tuple[np.ndarray, list[str]]:
    """(clearance [m] per point: distance to the nearest obstacle minus the vehicle's
    collision radius, +inf without obstacles; nearest obstacle's name per point)."""
    pts = np.asarray(points_ned_m, dtype=float).reshape(-1, 3)
    best = np.full(len(pts), np.inf)
    names = [""] * len(pts)
    for i, p in enumerate(pts):
        if not np.all(np.isfinite(p)):
            best[i] = np.nan
            continue
        for o in obstacles:
            d = o.distance_m(p)
            if d < best[i]:
                best[i], names[i] = d, o.name
    return best - radius_m, names


def altitude_error_m(path: CompiledPath, points_ned_m: np.ndarray) -> np.ndarray:
    """Signed vertical error [m, up-positive: above the path] of each point (N, 3) against
    its closest point on the path (min distance over segments); NaN rows stay NaN."""
    pts = np.asarray(points_ned_m, dtype=float).reshape(-1, 3)
    out = np.full(len(pts), np.nan)
    ok = np.all(np.isfinite(pts), axis=1)
    if not ok.any():
        return out
    best = np.full(int(ok.sum()), np.inf)
    dz = np.zeros(int(ok.sum()))
    for seg in path.segments:
        c = seg.closest_batch(pts[ok])
        closer = c.distance_m < best
        best = np.where(closer, c.distance_m, best)
        dz = np.where(closer, c.x_star[:, 2] - pts[ok][:, 2], dz)  # down of x* minus down of p
    out[ok] = dz
    return out


def _outside_polygon_m(poly: Sequence[Sequence[float]], n: float, e: float) -> float:
    """Distance [m] from (n, e) to the polygon's boundary when outside it, else 0."""
    inside = False
    best = math.inf
    k = len(poly)
    for i in range(k):
        (n0, e0), (n1, e1) = poly[i][:2], poly[(i + 1) % k][:2]
        if (e0 > e) != (e1 > e) and n < n0 + (e - e0) * (n1 - n0) / (e1 - e0):
            inside = not inside
        dn, de = n1 - n0, e1 - e0
        t = ((n - n0) * dn + (e - e0) * de) / (dn * dn + de * de) if dn or de else 0.0
        t = min(1.0, max(0.0, t))
        best = min(best, math.hypot(n - (n0 + t * dn), e - (e0 + t * de)))
    return 0.0 if inside else best


def fence_excess_m(fence: Any, points_ned_m: np.ndarray, floor_rows: np.ndarray
                   ) -> tuple[np.ndarray, list[str]]:
    """(how far beyond the geofence [m] each point is, 0 inside; the kind of the worst
    excess per point: 'ceiling' | 'floor' | 'distance' | 'polygon' | ''). The floor counts
    only where ``floor_rows`` is True."""
    pts = np.asarray(points_ned_m, dtype=float).reshape(-1, 3)
    excess = np.zeros(len(pts))
    kinds = [""] * len(pts)
    for i, p in enumerate(pts):
        if not np.all(np.isfinite(p)):
            continue
        alt = -float(p[2])
        cands = [(alt - fence.max_altitude_m, "ceiling"),
                 (math.hypot(p[0], p[1]) - fence.max_horizontal_m, "distance")]
        if floor_rows[i]:
            cands.append((fence.min_altitude_m - alt, "floor"))
        if fence.polygon:
            cands.append((_outside_polygon_m(fence.polygon, float(p[0]), float(p[1])),
                          "polygon"))
        worst, kind = max(cands)
        if worst > 0.0:
            excess[i], kinds[i] = worst, kind
    return excess, kinds


def reconverge_index(t_s: np.ndarray, xte_m: np.ndarray, t_ref_s: float, threshold_m: float,
                     settle_s: float) -> int | None:
    """First row at or after t_ref_s from which xte stays below threshold_m for settle_s
    seconds (or to the end of the series); None if there is none."""
    n = len(t_s)
    below = np.asarray(xte_m < threshold_m)
    next_bad = np.full(n + 1, n)
    for i in range(n - 1, -1, -1):
        next_bad[i] = i if not below[i] else next_bad[i + 1]
    ends = np.searchsorted(t_s, t_s + settle_s, side="right")  # first row past the window
    start = int(np.searchsorted(t_s, t_ref_s - 1e-9, side="left"))
    for i in range(start, n):
        if below[i] and next_bad[i] >= ends[i]:
            return i
    return None


@dataclass(frozen=True)
class RunContext:
    """What the metrics need besides the trace: the compiled path, the world's obstacles
    (objects with ``name`` and ``distance_m(p)``), the vehicle's collision radius [m], the
    disturbance window [s] (None: no disturbance), threshold [m] and settle time [s]."""

    path: CompiledPath
    obstacles: tuple[Any, ...]
    vehicle_radius_m: float
    disturbance_s: tuple[float, float] | None
    threshold_m: float = 0.1
    settle_s: float = 2.0
    geofence: Any = None
    """The mission's gcs.mission Geofence (None: no fence, no breach metrics)."""


def _r(x: float | None, nd: int = 4) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return round(float(x), nd)


def compute_metrics(trace: Trace, ctx: RunContext) -> dict[str, Any]:
    """The figures of a run as a JSON-ready dict (see the module docstring)."""
    t = trace.t_s
    released = trace.released_s if trace.released_s is not None else (t[0] if len(t) else 0.0)
    phases = np.array(trace.phase, dtype=object)
    win = (t >= released - 1e-9) & (phases != "transit") if len(t) else np.zeros(0, bool)
    xte = path_distance_m(ctx.path, trace.truth_ned_m)
    out: dict[str, Any] = {}
    tw, xw = t[win], xte[win]
    finite = np.isfinite(xw)
    out["xte_rms_m"] = _r(float(np.sqrt(np.mean(xw[finite] ** 2)))) if finite.any() else None
    out["xte_max_m"] = _r(float(np.max(xw[finite]))) if finite.any() else None

    dist = ctx.disturbance_s
    t_ref = released if dist is None else max(dist[1], released)
    out["disturbance_s"] = None if dist is None else [_r(dist[0], 3), _r(dist[1], 3)]
    if finite.any():
        xw_f = np.where(finite, xw, np.inf)
        i = reconverge_index(tw, xw_f, t_ref, ctx.threshold_m, ctx.settle_s)
    else:
        i = None
    out["reconverge_s"] = None if i is None else _r(float(tw[i] - t_ref), 3)
    out["reconverged_at_s"] = None if i is None else _r(float(tw[i]), 3)
    after = None
    if i is not None:
        settled = tw >= tw[i] + ctx.settle_s - 1e-9
        if settled.any() and np.isfinite(xw[settled]).any():
            after = float(np.nanmax(xw[settled]))
    out["xte_max_after_recovery_m"] = _r(after)
    from_a = tw >= (dist[0] if dist is not None else released) - 1e-9
    sel = xw[from_a & finite]
    out["max_deviation_m"] = _r(float(sel.max())) if len(sel) else None
    gap = np.linalg.norm(trace.truth_ned_m - trace.ref_ned_m, axis=1)[win]
    gap = gap[np.isfinite(gap)]
    out["max_reference_gap_m"] = _r(float(gap.max())) if len(gap) else None

    if ctx.obstacles:
        clear, names = clearance_m(ctx.obstacles, trace.truth_ned_m, ctx.vehicle_radius_m)
        ok = np.isfinite(clear)
        if ok.any():
            j = int(np.nanargmin(np.where(ok, clear, np.inf)))
            out["min_clearance_m"] = _r(float(clear[j]))
            out["min_clearance_at"] = {
                "t_s": _r(float(t[j]), 3), "obstacle": names[j],
                "position_ned_m": [_r(v, 3) for v in trace.truth_ned_m[j]]}
        else:
            out["min_clearance_m"] = None
    else:
        out["min_clearance_m"] = None
    hits = trace.collisions()
    out["collision"] = bool(hits)
    out["collisions"] = len(hits)
    out["collision_events"] = [e.to_dict() for e in hits]

    along = along_track_m(ctx.path, trace.truth_ned_m, trace.segment)
    aw = along[win]
    aw_f = aw[np.isfinite(aw)]
    out["along_track_max_m"] = _r(float(aw_f.max())) if len(aw_f) else None
    out["along_track_final_m"] = _r(float(aw_f[-1])) if len(aw_f) else None
    out["mission_progress"] = _r(float(trace.progress[win][-1])) if win.any() else None
    last = trace.truth_ned_m[np.all(np.isfinite(trace.truth_ned_m), axis=1)]
    final = last[-1] if len(last) else None
    out["final_position_ned_m"] = None if final is None else [_r(v, 3) for v in final]
    out["final_position_error_m"] = None if final is None else _r(
        float(np.linalg.norm(final - np.asarray(ctx.path.end_point))))
    alt_err = altitude_error_m(ctx.path, trace.truth_ned_m)[win]
    alt_err = alt_err[np.isfinite(alt_err)]
    out["max_altitude_error_m"] = _r(float(np.max(np.abs(alt_err)))) if len(alt_err) else None
    ups = -trace.truth_ned_m[:, 2] if len(t) else np.zeros(0)
    ups = ups[np.isfinite(ups)]
    out["max_altitude_m"] = _r(float(ups.max())) if len(ups) else None
    if ctx.geofence is not None and len(t):
        excess, kinds = fence_excess_m(ctx.geofence, trace.truth_ned_m, win)
        outside = excess > 0.0
        starts = np.flatnonzero(outside & ~np.concatenate([[False], outside[:-1]]))
        out["fence_breaches"] = len(starts)
        out["fence_breach_max_m"] = _r(float(excess.max())) if outside.any() else 0.0
        out["fence_breach_first"] = None if not len(starts) else {
            "t_s": _r(float(t[starts[0]]), 3), "kind": kinds[int(starts[0])]}
    else:
        out["fence_breaches"] = None
    out["completed"] = bool(trace.completed)
    out["estimate_resets"] = sum(1 for e in trace.events if e.kind == "estimate-reset")
    out["reacquisitions"] = sum(1 for e in trace.events if e.kind == "reacquire")
    out["follow_s"] = _r(float(t[-1] - released), 3) if len(t) else None
    out["released_s"] = _r(released, 3)
    out["ended_by"] = trace.ended_by
    out["outcome"] = trace.outcome
    return out


@dataclass(frozen=True)
class Check:
    """One expectation against the run: passed, the measured value and a sentence."""

    metric: str
    requirement: str
    value: Any
    passed: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"metric": self.metric, "requirement": self.requirement, "value": self.value,
                "passed": self.passed}


FENCE_RULE = "fence_breaches <= 0 (a geofence breach fails the run unless expected)"


def check_expectations(expectations: Sequence[Expectation], metrics: dict[str, Any]
                       ) -> list[Check]:
    """Each expectation checked against ``metrics`` (a missing/None value fails), plus the
    implicit fence rule: with a geofence, a breach fails the run unless an expectation names
    ``fence_breaches`` (then that expectation decides)."""
    checks = []
    if metrics.get("fence_breaches") is not None and not any(
            e.metric == "fence_breaches" for e in expectations):
        n = metrics["fence_breaches"]
        checks.append(Check("fence_breaches", FENCE_RULE,
                            {"breaches": n, "max_m": metrics.get("fence_breach_max_m"),
                             "first": metrics.get("fence_breach_first")}, n == 0))
    for e in expectations:
        req = e.describe()
        if e.kind == "bool":
            value = metrics.get(e.metric)
            checks.append(Check(e.metric, req, value, value is e.value))
        elif e.kind == "bound":
            value = metrics.get(e.metric)
            lo, hi = e.value
            ok = value is not None and (lo is None or value >= lo) and (hi is None or value <= hi)
            checks.append(Check(e.metric, req, value, bool(ok)))
        elif e.kind == "near":
            point, r = e.value
            final = metrics.get("final_position_ned_m")
            dist = None if final is None else round(float(np.linalg.norm(
                np.asarray(final, dtype=float) - np.asarray(point, dtype=float))), 4)
            checks.append(Check(e.metric, req, {"final": final, "distance_m": dist},
                                dist is not None and dist <= r))
        else:
            names = [c["detail"] for c in metrics.get("collision_events", [])]
            hit = any(e.value in n.split(", ") for n in names)
            checks.append(Check(e.metric, req, names, hit))
    return checks
