"""PX4's ControlMath helpers (re-derived from their documented behaviour, not transcribed).

- `limit_tilt`: rotate a unit body z axis towards a reference axis until it is within a maximum
  angle of it (any direction, including horizontal or upside down);
- `body_z_to_attitude` / `thrust_to_attitude`: attitude from a thrust direction and a heading,
  PX4's construction (body x = heading's right axis x body z; nose kept forward upside down;
  body x pointing down when the thrust is horizontal); the collective is the thrust norm;
- `constrain_xy`: v0 + s * v1 with the largest s keeping the norm within a limit (v0 first);
- `cross_sphere_line`: the point a sphere around the vehicle crosses the line prev -> curr,
  PX4's L1-like look-ahead for waypoint lines;
- `add_if_not_nan`: NaN-aware sum (NaN means "not set" in PX4 setpoints).

Frames: NED, unit vectors as 3-tuples; quaternions (w, x, y, z) body FRD -> NED. Pure floats.
"""

from __future__ import annotations

import math

from contract.frames import quat_from_dcm_columns

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def is_finite(v: float | None) -> bool:
    """True for a finite float (None and NaN mean "not set")."""
    return v is not None and math.isfinite(v)


def add_if_not_nan(a: float, b: float) -> float:
    """a + b, where a NaN summand counts as absent (NaN only when both are NaN)."""
    if not is_finite(b):
        return a
    if not is_finite(a):
        return b
    return a + b


def _norm(v: Vec) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def limit_tilt(body_z: Vec, ref_z: Vec, max_angle_rad: float) -> Vec:
    """Unit body z (NED) rotated in the plane of (ref_z, body_z) to at most max_angle from ref_z.

    Unchanged when already within the limit. When body_z is exactly opposite ref_z the
    rotation plane is undefined; the x axis is used (PX4's choice of a defined direction).
    """
    dot = body_z[0] * ref_z[0] + body_z[1] * ref_z[1] + body_z[2] * ref_z[2]
    dot = -1.0 if dot < -1.0 else (1.0 if dot > 1.0 else dot)
    angle = math.acos(dot)
    if angle <= max_angle_rad:
        return body_z
    # rejection of body_z from ref_z: the in-plane direction perpendicular to ref_z
    rx, ry, rz = (body_z[0] - dot * ref_z[0], body_z[1] - dot * ref_z[1],
                  body_z[2] - dot * ref_z[2])
    n = math.sqrt(rx * rx + ry * ry + rz * rz)
    if n < 1e-9:
        rx, ry, rz = 1.0, 0.0, 0.0
        n = 1.0
    rx, ry, rz = rx / n, ry / n, rz / n
    c, s = math.cos(max_angle_rad), math.sin(max_angle_rad)
    return (c * ref_z[0] + s * rx, c * ref_z[1] + s * ry, c * ref_z[2] + s * rz)


def body_z_to_attitude(body_z: Vec, yaw_rad: float) -> Quat:
    """Attitude (w, x, y, z) whose body z axis points along body_z (NED, any length) with the
    heading yaw_rad; a zero vector gives level."""
    n = _norm(body_z)
    if n * n < 1.1920929e-07:  # PX4: below float epsilon -> level
        body_z = (body_z[0], body_z[1], 1.0)
        n = _norm(body_z)
    z = (body_z[0] / n, body_z[1] / n, body_z[2] / n)
    y_c = (-math.sin(yaw_rad), math.cos(yaw_rad), 0.0)
    x = _cross(y_c, z)
    if z[2] < 0.0:  # upside down: keep the nose forward
        x = (-x[0], -x[1], -x[2])
    if abs(z[2]) < 1e-6:  # horizontal thrust: heading undefined, body x down
        x = (0.0, 0.0, 1.0)
    nx = _norm(x)
    x = (x[0] / nx, x[1] / nx, x[2] / nx)
    y = _cross(z, x)
    return quat_from_dcm_columns(x, y, z)


def thrust_to_attitude(thrust_ned: Vec, yaw_rad: float) -> tuple[Quat, Vec]:
    """(attitude, body thrust) for a normalised NED thrust vector and heading: the body z axis
    opposes the thrust, the body thrust is (0, 0, -|thrust|)."""
    q = body_z_to_attitude((-thrust_ned[0], -thrust_ned[1], -thrust_ned[2]), yaw_rad)
    return q, (0.0, 0.0, -_norm(thrust_ned))


def constrain_xy(v0: tuple[float, float], v1: tuple[float, float],
                 vmax: float) -> tuple[float, float]:
    """v0 + s * v1/|v1| limited to norm vmax with v0 given priority (PX4's constrainXY)."""
    sx, sy = v0[0] + v1[0], v0[1] + v1[1]
    if math.hypot(sx, sy) <= vmax:
        return sx, sy
    n0 = math.hypot(v0[0], v0[1])
    if n0 >= vmax:
        return v0[0] / n0 * vmax, v0[1] / n0 * vmax
    if math.hypot(v1[0] - v0[0], v1[1] - v0[1]) < 0.001:
        return v0[0] / n0 * vmax, v0[1] / n0 * vmax
    n1 = math.hypot(v1[0], v1[1])
    if n0 < 0.001:
        return v1[0] / n1 * vmax, v1[1] / n1 * vmax
    ux, uy = v1[0] / n1, v1[1] / n1
    m = ux * v0[0] + uy * v0[1]
    c = n0 * n0 - vmax * vmax
    s = -m + math.sqrt(m * m - c)
    return v0[0] + ux * s, v0[1] + uy * s


def cross_sphere_line(center: Vec, radius: float, line_a: Vec,
                      line_b: Vec) -> tuple[bool, Vec]:
    """(crosses, target) for a sphere around `center` and the segment line_a -> line_b.

    Crossing: the forward intersection with the line, or line_b once it is behind. No
    crossing: the foot of the perpendicular, clamped to line_a before it and line_b after it.
    A degenerate segment (< 1 cm) returns (True, (0, 0, 0)) untouched, as PX4's does.
    """
    ab = (line_b[0] - line_a[0], line_b[1] - line_a[1], line_b[2] - line_a[2])
    n = _norm(ab)
    if n < 0.01:
        return True, (0.0, 0.0, 0.0)
    u = (ab[0] / n, ab[1] / n, ab[2] / n)
    ca = (center[0] - line_a[0], center[1] - line_a[1], center[2] - line_a[2])
    along = ca[0] * u[0] + ca[1] * u[1] + ca[2] * u[2]
    d = (line_a[0] + u[0] * along, line_a[1] + u[1] * along, line_a[2] + u[2] * along)
    cd = _norm((center[0] - d[0], center[1] - d[1], center[2] - d[2]))
    past_b = ((center[0] - line_b[0]) * u[0] + (center[1] - line_b[1]) * u[1]
              + (center[2] - line_b[2]) * u[2]) > 0.0
    if radius > cd:
        if past_b:
            return True, line_b
        dx = math.sqrt(radius * radius - cd * cd)
        return True, (d[0] + u[0] * dx, d[1] + u[1] * dx, d[2] + u[2] * dx)
    res = d
    if along < 0.0:
        res = line_a
    if past_b:
        res = line_b
    return False, res
