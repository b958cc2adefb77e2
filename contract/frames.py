"""Quaternion and angle helpers on plain float tuples (fast in a per-step Python loop).

Conventions: quaternions are (w, x, y, z) rotating body FRD vectors into local NED (Hamilton
product); Euler angles are ZYX (yaw, then pitch, then roll) in radians, yaw 0 = north,
clockwise positive seen from above. ``contract.so3`` has the same rotations as numpy matrices.
"""

from __future__ import annotations

import math

Quat = tuple[float, float, float, float]
Vec = tuple[float, float, float]


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Quat:
    """ZYX Euler angles [rad] -> unit quaternion (w, x, y, z), body FRD -> NED."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quat_to_euler(q: Quat) -> Vec:
    """Unit quaternion -> ZYX Euler angles (roll, pitch, yaw) [rad]."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_conj(q: Quat) -> Quat:
    """Conjugate (the inverse of a unit quaternion)."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalize(q: Quat) -> Quat:
    """q / |q| (identity for a zero quaternion)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_dcm_z(q: Quat) -> Vec:
    """Body z axis (down, FRD) expressed in NED: third column of the rotation matrix."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z)


def quat_rotate(q: Quat, v: Vec) -> Vec:
    """Rotate vector v by q (body FRD -> NED for an attitude quaternion)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 * cross(q_vec, v); v' = v + w * t + cross(q_vec, t)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def quat_between(u: Vec, v: Vec) -> Quat:
    """Shortest rotation taking unit vector u onto unit vector v."""
    ux, uy, uz = u
    vx, vy, vz = v
    d = ux * vx + uy * vy + uz * vz
    cx = uy * vz - uz * vy
    cy = uz * vx - ux * vz
    cz = ux * vy - uy * vx
    if d < -1.0 + 1e-9:
        # antiparallel: rotate 180 deg about any axis perpendicular to u
        if abs(ux) < 0.9:
            ax, ay, az = 0.0, -uz, uy
        else:
            ax, ay, az = uz, 0.0, -ux
        n = math.sqrt(ax * ax + ay * ay + az * az)
        return (0.0, ax / n, ay / n, az / n)
    return quat_normalize((1.0 + d, cx, cy, cz))


def quat_from_dcm_columns(bx: Vec, by: Vec, bz: Vec) -> Quat:
    """Quaternion of the rotation matrix whose columns are bx, by, bz (body axes in NED)."""
    r00, r10, r20 = bx
    r01, r11, r21 = by
    r02, r12, r22 = bz
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return quat_normalize(q)


def attitude_from_body_z(body_z: Vec, yaw_rad: float) -> Quat:
    """Attitude whose body z axis (NED, unit) is body_z and whose heading is yaw_rad.

    The body x axis is the horizontal heading direction projected perpendicular to body_z
    (PX4's thrust-vector-plus-yaw construction).
    """
    zx, zy, zz = body_z
    # y_c: the heading's right-hand horizontal axis
    yx, yy = -math.sin(yaw_rad), math.cos(yaw_rad)
    # body_x = y_c x body_z
    bxx = yy * zz
    bxy = -yx * zz
    bxz = yx * zy - yy * zx
    if zz < 0.0:
        bxx, bxy, bxz = -bxx, -bxy, -bxz
    n = math.sqrt(bxx * bxx + bxy * bxy + bxz * bxz)
    if n < 1e-9:
        # thrust horizontal: choose body x pointing up
        bxx, bxy, bxz = 0.0, 0.0, 1.0
        n = 1.0
    bxx, bxy, bxz = bxx / n, bxy / n, bxz / n
    # body_y = body_z x body_x
    byx = zy * bxz - zz * bxy
    byy = zz * bxx - zx * bxz
    byz = zx * bxy - zy * bxx
    return quat_from_dcm_columns((bxx, bxy, bxz), (byx, byy, byz), (zx, zy, zz))


def yaw_of(q: Quat) -> float:
    """Heading [rad] of an attitude quaternion (ZYX yaw)."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def tilt_of(q: Quat) -> float:
    """Angle between body z and NED down [rad] (0 = level)."""
    c = q[0] * q[0] - q[1] * q[1] - q[2] * q[2] + q[3] * q[3]
    return math.acos(1.0 if c > 1.0 else (-1.0 if c < -1.0 else c))


def wrap_pi(a: float) -> float:
    """Angle wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
