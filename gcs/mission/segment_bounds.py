"""Closed-form extents of a path piece against fences: no sampling, cost independent of length.

A piece is a straight line (a line segment, or a transit between two points), an arc of a
circle in any plane (a circle segment, any number of turns) or a point (a hover). For each
piece this module gives, exactly (up to floating point):

* ``altitude_extremes``: the lowest and highest point (altitude = -down) [m];
* ``farthest_horizontal``: the point horizontally farthest from a centre [m NE];
* ``first_outside_polygon``: the first point (in flight order) outside a simple polygon.

Lines are linear in their parameter, so extremes of convex functions are at the ends. On an
arc P(b) = C + r (cos b u + sin b w) (bearing b over the swept interval) the altitude is a
first-order trigonometric polynomial (extremes at atan2 and +pi), the squared horizontal
distance a second-order one (extremes among the roots of a degree-4 polynomial in e^{ib}),
and a polygon edge's line is crossed where A cos b + B sin b = K. Between consecutive
crossings the inside/outside state is constant, so one point per interval decides it.
Frames: local NED [m]. Pure: numpy and math only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class LinePiece:
    """Straight piece from ``a`` to ``b`` [m NED]; parameter t in [0, 1]."""

    a: np.ndarray
    b: np.ndarray

    @property
    def lo(self) -> float:
        return 0.0

    @property
    def hi(self) -> float:
        return 1.0

    def at(self, t: float) -> np.ndarray:
        return self.a + (self.b - self.a) * t


@dataclass(frozen=True)
class ArcPiece:
    """Arc P(b) = c + r (cos b u + sin b w), bearing b from ``lo`` to ``hi`` [rad]
    (hi - lo <= 2 pi); ``forward``: flown from lo to hi (else from hi to lo)."""

    c: np.ndarray
    r: float
    u: np.ndarray
    w: np.ndarray
    lo: float
    hi: float
    forward: bool = True

    def at(self, b: float) -> np.ndarray:
        return self.c + self.r * (math.cos(b) * self.u + math.sin(b) * self.w)


Piece = LinePiece | ArcPiece


def piece_of(geom: object) -> Piece:
    """The piece a compiled segment (gcs.mission.geometry) flies along."""
    kind = getattr(geom, "kind", "")
    if kind == "circle":
        b0 = float(geom.start_bearing_rad)  # type: ignore[attr-defined]
        sweep = min(float(geom.sweep_rad), TWO_PI)  # type: ignore[attr-defined]
        b1 = b0 + float(geom.sign) * sweep  # type: ignore[attr-defined]
        return ArcPiece(
            np.asarray(geom.center, float), float(geom.radius_m),  # type: ignore[attr-defined]
            np.asarray(geom.u, float), np.asarray(geom.w, float),  # type: ignore[attr-defined]
            min(b0, b1), max(b0, b1), forward=b1 >= b0,
        )
    a = np.asarray(geom.start_point, float)  # type: ignore[attr-defined]
    b = np.asarray(geom.end_point, float)  # type: ignore[attr-defined]
    return LinePiece(a, b)


def _angles_in(base: Sequence[float], lo: float, hi: float) -> list[float]:
    """Every base + 2 pi k inside [lo, hi]."""
    out = []
    for a in base:
        k0 = math.floor((lo - a) / TWO_PI)
        for k in range(k0, k0 + 3):
            x = a + TWO_PI * k
            if lo <= x <= hi:
                out.append(x)
    return out


def _arc_candidates(p: ArcPiece, critical: Sequence[float]) -> list[float]:
    return [p.lo, p.hi, *_angles_in(critical, p.lo, p.hi)]


def altitude_extremes(p: Piece) -> tuple[tuple[float, np.ndarray], tuple[float, np.ndarray]]:
    """((lowest altitude [m], its point), (highest altitude [m], its point))."""
    if isinstance(p, LinePiece):
        pts = [p.a, p.b]
    else:
        base = math.atan2(float(p.w[2]), float(p.u[2]))
        pts = [p.at(b) for b in _arc_candidates(p, (base, base + math.pi))]
    alts = [-float(q[2]) for q in pts]
    i_lo, i_hi = int(np.argmin(alts)), int(np.argmax(alts))
    return (alts[i_lo], pts[i_lo]), (alts[i_hi], pts[i_hi])


def farthest_horizontal(p: Piece, centre_ne: Sequence[float]) -> tuple[float, np.ndarray]:
    """(largest horizontal distance [m] from ``centre_ne`` [m NE], the point there)."""
    c0 = np.asarray(centre_ne, float)
    if isinstance(p, LinePiece):
        pts = [p.a, p.b]  # distance is convex along a line: the maximum is at an end
    else:
        d = p.c[:2] - c0
        uh, wh = p.u[:2], p.w[:2]
        r = p.r
        # f(b) = const + a1 cos b + b1 sin b + a2 cos 2b + b2 sin 2b
        a1, b1 = 2 * r * float(d @ uh), 2 * r * float(d @ wh)
        a2, b2 = r * r * (float(uh @ uh) - float(wh @ wh)) / 2, r * r * float(uh @ wh)
        # f'(b) = 0 with z = e^{ib}, times z^2: a degree-4 polynomial in z
        coeffs = [b2 + 1j * a2, (b1 + 1j * a1) / 2, 0.0, (b1 - 1j * a1) / 2, b2 - 1j * a2]
        scale = max(abs(c) for c in coeffs)
        crit: list[float] = []
        if scale > 0.0 and math.isfinite(scale):
            # near-zero leading terms (a horizontal circle) are dropped: a lower degree
            while abs(coeffs[0]) <= 1e-12 * scale:
                coeffs = coeffs[1:]
            if len(coeffs) > 1:
                scaled = np.array(coeffs) / scale
                if np.all(np.isfinite(scaled)):
                    crit = [float(np.angle(z)) for z in np.roots(scaled) if np.isfinite(z)]
        pts = [p.at(b) for b in _arc_candidates(p, crit)]
    dists = [float(np.hypot(*(q[:2] - c0))) for q in pts]
    i = int(np.argmax(dists))
    return dists[i], pts[i]


def inside_polygon(n: float, e: float, poly: Sequence[Sequence[float]]) -> bool:
    """Even-odd rule (points on an edge may go either way)."""
    inside = False
    j = len(poly) - 1
    for i in range(len(poly)):
        ni, ei = float(poly[i][0]), float(poly[i][1])
        nj, ej = float(poly[j][0]), float(poly[j][1])
        if (ei > e) != (ej > e):
            n_cross = ni + (e - ei) * (nj - ni) / (ej - ei)
            if n < n_cross:
                inside = not inside
        j = i
    return inside


def _edge_crossings(p: Piece, q0: np.ndarray, q1: np.ndarray) -> list[float]:
    """Parameters where the piece's horizontal track meets the edge q0-q1 [m NE]."""
    edge = q1 - q0
    length2 = float(edge @ edge)
    if length2 == 0.0:
        return []
    normal = np.array([-edge[1], edge[0]])
    k = float(normal @ q0)
    out = []
    if isinstance(p, LinePiece):
        a, b = p.a[:2], p.b[:2]
        den = float(normal @ (b - a))
        if den != 0.0:
            t = (k - float(normal @ a)) / den
            if 0.0 <= t <= 1.0:
                out.append(t)
    else:
        big_a = p.r * float(normal @ p.u[:2])
        big_b = p.r * float(normal @ p.w[:2])
        rhs = k - float(normal @ p.c[:2])
        amp = math.hypot(big_a, big_b)
        if amp > 0.0 and abs(rhs) <= amp:
            phi, spread = math.atan2(big_b, big_a), math.acos(max(-1.0, min(1.0, rhs / amp)))
            out = _angles_in((phi + spread, phi - spread), p.lo, p.hi)
    on_edge = []
    for t in out:
        s = float((p.at(t)[:2] - q0) @ edge) / length2
        if -1e-9 <= s <= 1.0 + 1e-9:
            on_edge.append(t)
    return on_edge


def first_outside_polygon(p: Piece, poly: Sequence[Sequence[float]]) -> np.ndarray | None:
    """The first point of the piece (in flight order) outside the polygon [m NE], or None."""
    verts = [np.asarray(v, float) for v in poly]
    cuts = {p.lo, p.hi}
    for i in range(len(verts)):
        cuts.update(_edge_crossings(p, verts[i - 1], verts[i]))
    ts = sorted(cuts)
    forward = not isinstance(p, ArcPiece) or p.forward
    if not forward:
        ts = ts[::-1]
    if not inside_polygon(*map(float, p.at(ts[0])[:2]), poly):
        return p.at(ts[0])
    for t0, t1 in zip(ts, ts[1:], strict=False):
        mid = p.at((t0 + t1) / 2)
        if not inside_polygon(float(mid[0]), float(mid[1]), poly):
            return p.at(t0)  # where it crosses out
    return None
