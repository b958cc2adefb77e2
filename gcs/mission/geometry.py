"""Compiled segment geometry: closest point x*, offset D = x - x*, unit tangent T, sampling.

Pure (math + numpy). All points are local NED metres. Single-point methods take any
3-sequence (tuple, list or numpy array) and use plain float arithmetic (tiny numpy operations
cost about 1 us each; a whole closest-point query here costs about as much); they return
tuples of floats. Batch methods take an ``(N, 3)`` array and return numpy arrays.

Closest point (thesis eq. 2.1) is the argmin over the *segment*, not its carrier curve:

* Line: projection onto the segment, clipped to its ends. Beyond an end x* is that end and
  D is no longer perpendicular to T (see :mod:`gcs.mission.field` for what the field does).
  ``along_m`` is the clipped arc length from the start.
* Circle with a sweep of a full turn or more: the projection of x onto the circle (radial
  direction of x in the circle's plane). On the axis (every point is equally close) x* is
  *the circle's start point* (the point at ``start_bearing_deg``), by convention.
  ``along_m`` is measured on the first lap, in [0, 2 pi R); the sequencer counts laps by
  unwrapping the swept angle.
* Arc (sweep < one turn): as the circle when the projection falls on the arc, otherwise the
  nearer end (by angle, which is also nearer in distance).
* Hover: x* is the hover position, ``along_m`` is 0 and the tangent is the zero vector
  (a hover has no direction of travel).

Where x == x* (D = 0), ``d_vec`` is the zero vector and ``distance_m`` 0.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from math import atan2, cos, sin, sqrt

import numpy as np

from gcs.mission.model import Circle, Defaults, Hover, Line, Mission, Segment

TWO_PI = 2.0 * math.pi
Vec3T = tuple[float, float, float]
ZERO3: Vec3T = (0.0, 0.0, 0.0)
_AXIS_EPS_M = 1e-12


def xyz(x: Sequence[float] | np.ndarray) -> Vec3T:
    """Three plain floats from a 3-sequence (fast for numpy arrays and tuples)."""
    if type(x) is np.ndarray:
        a, b, c = x.tolist()
        return (a, b, c)
    a, b, c = x
    return (float(a), float(b), float(c))


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped into (-pi, pi].

    Deliberately not ``contract.frames.wrap_pi`` ([-pi, pi)): the sequencer unwraps a
    circle's swept angle with this, and an exact half-turn step must count as +pi (in the
    direction of travel). With [-pi, pi) a re-acquisition exactly opposite the last point
    (test_mission_sequencer's test_re_acquiring_a_circle_counts_its_sweep_from_there) reads
    progress 0.0 instead of 0.75. Elsewhere the two agree bit for bit."""
    a = math.fmod(angle_rad + math.pi, TWO_PI)
    if a <= 0.0:
        a += TWO_PI
    return a - math.pi


@dataclass(slots=True)
class Closest:
    """Closest point on a segment to a query point x.

    x_star [m, NED]; tangent: unit, direction of travel (zero for hovers); along_m: arc
    length from the segment start to x*, clipped to the segment [m]; d_vec = x - x* [m];
    distance_m = |d_vec| [m]. Vectors are tuples of 3 floats.
    """

    x_star: Vec3T
    tangent: Vec3T
    along_m: float
    d_vec: Vec3T
    distance_m: float


@dataclass(slots=True)
class ClosestBatch:
    """:class:`Closest` for N points: x_star, tangent, d_vec (N, 3); along_m, distance_m (N,)."""

    x_star: np.ndarray
    tangent: np.ndarray
    along_m: np.ndarray
    d_vec: np.ndarray
    distance_m: np.ndarray


def as_points(points: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """(N, 3) float64 array view/copy of ``points``; raises ValueError on another shape."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1 and p.shape[0] == 3:
        p = p.reshape(1, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {p.shape}")
    return p


class SegmentGeometry(ABC):
    """Common interface of the compiled segments (line, circle, hover).

    Attributes: index (position in the mission), kind ("line" | "circle" | "hover"),
    length_m (arc length; 0 for hovers), start_point / end_point [m, NED], eta_trav
    (resolved speed, 0 for hovers) and eta_conv [m/s], k_f [1/m], duration_s (hover hold
    time; 0 for travelling segments), nominal_time_s (length / eta_trav, or the hover
    duration).
    """

    __slots__ = ("index", "kind", "length_m", "start_point", "end_point", "eta_trav",
                 "eta_conv", "k_f", "duration_s", "nominal_time_s")

    index: int
    kind: str
    length_m: float
    start_point: Vec3T
    end_point: Vec3T
    eta_trav: float
    eta_conv: float
    k_f: float
    duration_s: float
    nominal_time_s: float

    def _init_common(self, index: int, kind: str, length_m: float, start: Vec3T, end: Vec3T,
                     eta_trav: float, eta_conv: float, k_f: float, duration_s: float) -> None:
        self.index = index
        self.kind = kind
        self.length_m = float(length_m)
        self.start_point = start
        self.end_point = end
        self.eta_trav = float(eta_trav)
        self.eta_conv = float(eta_conv)
        self.k_f = float(k_f)
        self.duration_s = float(duration_s)
        if kind == "hover":
            self.nominal_time_s = self.duration_s
        else:
            self.nominal_time_s = self.length_m / self.eta_trav

    @abstractmethod
    def locate(self, px: float, py: float, pz: float) -> tuple[float, ...]:
        """Fast closest point: a tuple
        (xs, ys, zs, tx, ty, tz, along_m, dx, dy, dz, distance_m, raw, at_end).

        ``raw`` is the unclipped progress coordinate: for a line the signed projection onto
        it [m]; for a circle the swept angle of x's projection in [0, 2 pi) [rad]; 0 for a
        hover. ``at_end`` is True when x* is an end point reached by clipping (x lies past
        an end of a line or an arc), where D is not perpendicular to T.
        """

    def closest(self, x: Sequence[float] | np.ndarray) -> Closest:
        """Closest point on the segment to x [m, NED]; see the module docstring."""
        px, py, pz = xyz(x)
        r = self.locate(px, py, pz)
        return Closest((r[0], r[1], r[2]), (r[3], r[4], r[5]), r[6], (r[7], r[8], r[9]), r[10])

    @abstractmethod
    def closest_batch(self, points: np.ndarray) -> ClosestBatch:
        """:meth:`closest` for an (N, 3) array of points."""

    @abstractmethod
    def offsets_soa(self, px: np.ndarray, py: np.ndarray, pz: np.ndarray) -> tuple:
        """Batch kernel on component arrays (n,) each: (dx, dy, dz, tx, ty, tz, at_end) with
        D = x - x*, the unit tangent (arrays or floats when constant) and a boolean mask of
        the points whose x* is a clipped end (None when there are none)."""

    @abstractmethod
    def sample(self, s_m: float) -> tuple[Vec3T, Vec3T, Vec3T]:
        """(position, unit tangent, curvature vector [1/m]) at arc length s_m (clipped)."""

    def distance(self, x: Sequence[float] | np.ndarray) -> float:
        """Distance from x to the segment [m]."""
        px, py, pz = xyz(x)
        return self.locate(px, py, pz)[10]

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(index={self.index}, length_m={self.length_m:.3f}, "
                f"start={self.start_point}, end={self.end_point})")


class LineGeometry(SegmentGeometry):
    """Straight segment from ``start_point`` to ``end_point``; unit direction ``direction``."""

    __slots__ = ("ax", "ay", "az", "ux", "uy", "uz", "direction", "_a", "_u", "_k")

    def __init__(self, index: int, start: Vec3T, end: Vec3T, eta_trav: float,
                 eta_conv: float, k_f: float):
        length = math.dist(start, end)
        if not length > 0.0:
            raise ValueError("a line needs two distinct points")
        self._init_common(index, "line", length, start, end, eta_trav, eta_conv, k_f, 0.0)
        self.ax, self.ay, self.az = start
        self.ux = (end[0] - start[0]) / length
        self.uy = (end[1] - start[1]) / length
        self.uz = (end[2] - start[2]) / length
        self.direction = (self.ux, self.uy, self.uz)
        self._k = (self.ax, self.ay, self.az, self.ux, self.uy, self.uz, self.length_m)
        self._a = np.array(start, dtype=np.float64)
        self._u = np.array(self.direction, dtype=np.float64)

    def locate(self, px: float, py: float, pz: float) -> tuple[float, ...]:
        ax, ay, az, ux, uy, uz, length = self._k
        raw = (px - ax) * ux + (py - ay) * uy + (pz - az) * uz
        end = True
        if raw < 0.0:
            s = 0.0
        elif raw > length:
            s = length
        else:
            s = raw
            end = False
        xs = ax + s * ux
        ys = ay + s * uy
        zs = az + s * uz
        dx = px - xs
        dy = py - ys
        dz = pz - zs
        return (xs, ys, zs, ux, uy, uz, s, dx, dy, dz, sqrt(dx * dx + dy * dy + dz * dz), raw,
                end)

    def closest_batch(self, points: np.ndarray) -> ClosestBatch:
        p = as_points(points)
        s = p @ self._u - float(self._a @ self._u)
        np.clip(s, 0.0, self.length_m, out=s)
        xs = self._a + s[:, None] * self._u
        d = p - xs
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        tangent = np.broadcast_to(self._u, p.shape).copy()
        return ClosestBatch(xs, tangent, s, d, dist)

    def offsets_soa(self, px: np.ndarray, py: np.ndarray, pz: np.ndarray) -> tuple:
        ux, uy, uz = self.direction
        dx = px - self.ax
        dy = py - self.ay
        dz = pz - self.az
        s = dx * ux
        s += dy * uy
        s += dz * uz
        at_end = (s < 0.0) | (s > self.length_m)
        if at_end.any():
            np.clip(s, 0.0, self.length_m, out=s)
        else:
            at_end = None
        dx -= s * ux
        dy -= s * uy
        dz -= s * uz
        return dx, dy, dz, ux, uy, uz, at_end

    def sample(self, s_m: float) -> tuple[Vec3T, Vec3T, Vec3T]:
        s = min(max(float(s_m), 0.0), self.length_m)
        return ((self.ax + s * self.ux, self.ay + s * self.uy, self.az + s * self.uz),
                self.direction, ZERO3)


class CircleGeometry(SegmentGeometry):
    """Circle/arc: ``center``, ``radius_m``, unit ``normal``, in-plane basis ``u`` (bearing 0)
    and ``w`` (bearing 90 deg), ``start_bearing_rad``, ``sweep_rad`` (total swept angle) and
    ``sign`` (+1 cw: bearing increases, -1 ccw)."""

    __slots__ = ("cx", "cy", "cz", "nx", "ny", "nz", "ux", "uy", "uz", "wx", "wy", "wz",
                 "radius_m", "start_bearing_rad", "sweep_rad", "sign", "full",
                 "center", "normal", "u", "w", "_c", "_n", "_u", "_w", "_cb0", "_sb0", "_k")

    def __init__(self, index: int, center: Vec3T, radius_m: float, normal: Vec3T, u: Vec3T,
                 w: Vec3T, start_bearing_rad: float, sweep_rad: float, clockwise: bool,
                 eta_trav: float, eta_conv: float, k_f: float):
        if not (radius_m > 0.0 and sweep_rad > 0.0):
            raise ValueError("a circle needs radius > 0 and sweep > 0")
        self.center = center
        self.cx, self.cy, self.cz = center
        self.normal = normal
        self.nx, self.ny, self.nz = normal
        self.u = u
        self.ux, self.uy, self.uz = u
        self.w = w
        self.wx, self.wy, self.wz = w
        self.radius_m = float(radius_m)
        self.start_bearing_rad = float(start_bearing_rad)
        self.sweep_rad = float(sweep_rad)
        self.sign = 1.0 if clockwise else -1.0
        self.full = self.sweep_rad >= TWO_PI - 1e-12
        self._k = (self.cx, self.cy, self.cz, *u, *w, self.radius_m, self.start_bearing_rad,
                   self.sign, self.sweep_rad, not self.full)
        self._cb0 = math.cos(self.start_bearing_rad)
        self._sb0 = math.sin(self.start_bearing_rad)
        self._c = np.array(center, dtype=np.float64)
        self._n = np.array(normal, dtype=np.float64)
        self._u = np.array(u, dtype=np.float64)
        self._w = np.array(w, dtype=np.float64)
        start = self._point(0.0)
        end = self._point(self.sweep_rad)
        self._init_common(index, "circle", self.radius_m * self.sweep_rad, start, end,
                          eta_trav, eta_conv, k_f, 0.0)

    def _point(self, sweep: float) -> Vec3T:
        b = self.start_bearing_rad + self.sign * sweep
        cb, sb = math.cos(b), math.sin(b)
        r = self.radius_m
        return (self.cx + r * (cb * self.ux + sb * self.wx),
                self.cy + r * (cb * self.uy + sb * self.wy),
                self.cz + r * (cb * self.uz + sb * self.wz))

    def locate(self, px: float, py: float, pz: float) -> tuple[float, ...]:
        cx, cy, cz, ux, uy, uz, wx, wy, wz, r, b0, sg, sweep_max, arc = self._k
        rx = px - cx
        ry = py - cy
        rz = pz - cz
        # In-plane coordinates (u, w are perpendicular to the normal).
        a = rx * ux + ry * uy + rz * uz
        b = rx * wx + ry * wy + rz * wz
        rho = sqrt(a * a + b * b)
        if rho > _AXIS_EPS_M:
            cb = a / rho
            sb = b / rho
            raw = (sg * (atan2(b, a) - b0)) % TWO_PI
            if raw >= TWO_PI:
                raw = 0.0
        else:  # on the axis: the start point, by convention
            cb = self._cb0
            sb = self._sb0
            raw = 0.0
        sweep = raw
        end = False
        if arc and raw > sweep_max:
            # Off the arc: the nearer end (by angle).
            sweep = sweep_max if raw - sweep_max < TWO_PI - raw else 0.0
            bearing = b0 + sg * sweep
            cb = cos(bearing)
            sb = sin(bearing)
            end = True
        dx = rx - r * (cb * ux + sb * wx)
        dy = ry - r * (cb * uy + sb * wy)
        dz = rz - r * (cb * uz + sb * wz)
        return (px - dx, py - dy, pz - dz,
                sg * (wx * cb - ux * sb), sg * (wy * cb - uy * sb), sg * (wz * cb - uz * sb),
                r * sweep, dx, dy, dz, sqrt(dx * dx + dy * dy + dz * dz), raw, end)

    def closest_batch(self, points: np.ndarray) -> ClosestBatch:
        p = as_points(points)
        r = p - self._c
        h = r @ self._n
        q = r - h[:, None] * self._n
        a = q @ self._u
        b = q @ self._w
        rho = np.hypot(a, b)
        axis = rho <= _AXIS_EPS_M
        raw = np.mod(self.sign * (np.arctan2(b, a) - self.start_bearing_rad), TWO_PI)
        raw[raw >= TWO_PI] = 0.0
        raw[axis] = 0.0
        safe = np.where(axis, 1.0, rho)
        cb = np.where(axis, self._cb0, a / safe)
        sb = np.where(axis, self._sb0, b / safe)
        sweep = raw
        if not self.full:
            off = raw > self.sweep_rad
            if np.any(off):
                to_end = (raw - self.sweep_rad) < (TWO_PI - raw)
                sweep = np.where(off, np.where(to_end, self.sweep_rad, 0.0), raw)
                bearing = self.start_bearing_rad + self.sign * sweep
                cb = np.where(off, np.cos(bearing), cb)
                sb = np.where(off, np.sin(bearing), sb)
        radial = cb[:, None] * self._u + sb[:, None] * self._w
        xs = self._c + self.radius_m * radial
        tangent = self.sign * (cb[:, None] * self._w - sb[:, None] * self._u)
        d = p - xs
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        return ClosestBatch(xs, tangent, self.radius_m * sweep, d, dist)

    def offsets_soa(self, px: np.ndarray, py: np.ndarray, pz: np.ndarray) -> tuple:
        ux, uy, uz = self.u
        wx, wy, wz = self.w
        rx = px - self.cx
        ry = py - self.cy
        rz = pz - self.cz
        a = rx * ux
        a += ry * uy
        a += rz * uz
        b = rx * wx
        b += ry * wy
        b += rz * wz
        rho = np.hypot(a, b)
        axis = rho <= _AXIS_EPS_M
        at_end = None
        if axis.any():
            a[axis] = self._cb0
            b[axis] = self._sb0
            rho[axis] = 1.0
        if not self.full:
            # Off-arc test without atan2: psi = sign * (bearing - start bearing), in
            # components c ~ cos(psi), s ~ sin(psi) (both scaled by rho).
            c = a * self._cb0 + b * self._sb0
            sn = self.sign * (b * self._cb0 - a * self._sb0)
            ce, se = math.cos(self.sweep_rad), math.sin(self.sweep_rad)
            past_end = sn * ce - c * se  # ~ sin(psi - sweep)
            if self.sweep_rad <= math.pi:
                off = (sn < 0.0) | (past_end > 0.0)
            else:
                off = (sn < 0.0) & (past_end > 0.0)
            if off.any():
                to_end = (c[off] * ce + sn[off] * se) > c[off]
                bearing = self.start_bearing_rad + self.sign * np.where(
                    to_end, self.sweep_rad, 0.0)
                a[off] = np.cos(bearing)
                b[off] = np.sin(bearing)
                rho[off] = 1.0
                at_end = off
        np.divide(a, rho, out=a)  # cos(bearing)
        np.divide(b, rho, out=b)  # sin(bearing)
        r = self.radius_m
        rx -= r * (a * ux + b * wx)
        ry -= r * (a * uy + b * wy)
        rz -= r * (a * uz + b * wz)
        sg = self.sign
        tx = sg * (wx * a - ux * b)
        ty = sg * (wy * a - uy * b)
        tz = sg * (wz * a - uz * b)
        return rx, ry, rz, tx, ty, tz, at_end

    def sample(self, s_m: float) -> tuple[Vec3T, Vec3T, Vec3T]:
        s = min(max(float(s_m), 0.0), self.length_m)
        b = self.start_bearing_rad + self.sign * (s / self.radius_m)
        cb, sb = math.cos(b), math.sin(b)
        ex = cb * self.ux + sb * self.wx
        ey = cb * self.uy + sb * self.wy
        ez = cb * self.uz + sb * self.wz
        r = self.radius_m
        sg = self.sign
        pos = (self.cx + r * ex, self.cy + r * ey, self.cz + r * ez)
        tangent = (sg * (self.wx * cb - self.ux * sb), sg * (self.wy * cb - self.uy * sb),
                   sg * (self.wz * cb - self.uz * sb))
        k = 1.0 / r
        return pos, tangent, (-k * ex, -k * ey, -k * ez)

    def point_at_sweep(self, sweep_rad: float) -> Vec3T:
        """The point after sweeping ``sweep_rad`` from the start (any real angle) [m, NED]."""
        return self._point(float(sweep_rad))


class HoverGeometry(SegmentGeometry):
    """Hold ``position`` for ``duration_s``; x* is always the position, tangent zero."""

    __slots__ = ("position", "hx", "hy", "hz", "_p")

    def __init__(self, index: int, position: Vec3T, duration_s: float, eta_conv: float,
                 k_f: float):
        self.position = position
        self.hx, self.hy, self.hz = position
        self._p = np.array(position, dtype=np.float64)
        self._init_common(index, "hover", 0.0, position, position, 0.0, eta_conv, k_f,
                          duration_s)

    def locate(self, px: float, py: float, pz: float) -> tuple[float, ...]:
        dx = px - self.hx
        dy = py - self.hy
        dz = pz - self.hz
        return (self.hx, self.hy, self.hz, 0.0, 0.0, 0.0, 0.0, dx, dy, dz,
                sqrt(dx * dx + dy * dy + dz * dz), 0.0, False)

    def closest_batch(self, points: np.ndarray) -> ClosestBatch:
        p = as_points(points)
        d = p - self._p
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        n = p.shape[0]
        return ClosestBatch(np.broadcast_to(self._p, p.shape).copy(), np.zeros((n, 3)),
                            np.zeros(n), d, dist)

    def offsets_soa(self, px: np.ndarray, py: np.ndarray, pz: np.ndarray) -> tuple:
        return px - self.hx, py - self.hy, pz - self.hz, 0.0, 0.0, 0.0, None

    def sample(self, s_m: float) -> tuple[Vec3T, Vec3T, Vec3T]:
        return self.position, ZERO3, ZERO3


def point_geometry(position: Vec3T, eta_conv: float, k_f: float, index: int = -1
                   ) -> HoverGeometry:
    """A hold point (hover of unlimited duration) used to hold at the mission start/end."""
    return HoverGeometry(index, position, math.inf, eta_conv, k_f)


def compile_segment(seg: Segment | Line | Circle | Hover, defaults: Defaults, index: int
                    ) -> SegmentGeometry:
    """Geometry of one validated segment with its coefficients resolved from ``defaults``."""
    eta_conv = seg.convergence_speed if seg.convergence_speed is not None else (
        defaults.convergence_speed)
    k_f = seg.k_f if seg.k_f is not None else defaults.k_f
    if seg.type == "hover":
        return HoverGeometry(index, seg.start_point(), seg.duration_s, eta_conv, k_f)
    eta_trav = seg.speed if seg.speed is not None else defaults.speed
    if seg.type == "line":
        return LineGeometry(index, seg.start_point(), seg.end_point(), eta_trav, eta_conv, k_f)
    u, w = seg.basis()
    return CircleGeometry(index, tuple(map(float, seg.center)), seg.radius, seg.normal_ned,
                          u, w, math.radians(seg.start_bearing_deg), seg.sweep_rad,
                          seg.direction == "cw", eta_trav, eta_conv, k_f)


@dataclass(frozen=True)
class CompiledPath:
    """A mission's segments compiled for guidance (immutable).

    segments: the per-segment geometries in mission order; finish: "land" | "hold";
    name: the mission name.
    """

    segments: tuple[SegmentGeometry, ...]
    finish: str = "land"
    name: str = ""

    def __post_init__(self) -> None:
        if not self.segments:
            raise ValueError("a path needs at least one segment")

    def __len__(self) -> int:
        return len(self.segments)

    @property
    def start_point(self) -> Vec3T:
        """Where the mission starts [m, NED]."""
        return self.segments[0].start_point

    @property
    def end_point(self) -> Vec3T:
        """Where the mission ends [m, NED]."""
        return self.segments[-1].end_point

    @property
    def length_m(self) -> float:
        """Total travelled arc length [m]."""
        return sum(s.length_m for s in self.segments)

    @property
    def nominal_time_s(self) -> float:
        """Length / speed of every segment plus hover durations (no ramps) [s]."""
        return sum(s.nominal_time_s for s in self.segments)

    def nearest_segment(self, x: Sequence[float] | np.ndarray, prefer_from: int = 0,
                        tie_tolerance_m: float = 0.01) -> tuple[int, float]:
        """(index, distance_m) of the segment nearest to x.

        Segments within ``tie_tolerance_m`` of the nearest distance tie; a tie goes to the
        first of them in mission order counting from ``prefer_from`` (wrapping around).
        """
        px, py, pz = xyz(x)
        dists = [s.locate(px, py, pz)[10] for s in self.segments]
        best = min(dists)
        n = len(dists)
        for k in range(n):
            i = (prefer_from + k) % n
            if dists[i] <= best + tie_tolerance_m:
                return i, dists[i]
        raise AssertionError("unreachable: the minimum is always a candidate")

    def polyline(self, step_m: float = 0.05) -> np.ndarray:
        """Points along the whole path every ~step_m (for previews and plots), (N, 3)."""
        pts: list[Vec3T] = []
        for seg in self.segments:
            n = max(1, int(math.ceil(seg.length_m / step_m)))
            pts += [seg.sample(seg.length_m * k / n)[0] for k in range(n + 1)]
        return np.array(pts, dtype=np.float64)


def compile_path(mission: Mission) -> CompiledPath:
    """Compile a validated mission into per-segment geometry with resolved coefficients."""
    segs = tuple(compile_segment(s, mission.defaults, i) for i, s in enumerate(mission.segments))
    return CompiledPath(segs, mission.finish, mission.name)
