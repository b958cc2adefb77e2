"""Small SO(3) helpers for the pure controllers: hat/vee, exponential and logarithm maps,
quaternion conversion and heading.

Rotation matrices are 3x3 numpy arrays rotating body FRD vectors into local NED (R @ v_frd =
v_ned). Quaternions are (w, x, y, z) with the same meaning. Angles in radians.
"""

from __future__ import annotations

import math

import numpy as np

_SMALL_ANGLE_RAD = 1e-6


def hat(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix of a 3-vector: hat(a) @ b == cross(a, b)."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (cheaper than numpy.cross for single vectors)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def det3(m: np.ndarray) -> float:
    """Determinant of a 3x3 matrix."""
    return float(m[0] @ cross3(m[1], m[2]))


def vee(m: np.ndarray) -> np.ndarray:
    """Inverse of hat: the 3-vector of a skew-symmetric 3x3 matrix (its skew part if not)."""
    return np.array(
        [
            0.5 * (m[2, 1] - m[1, 2]),
            0.5 * (m[0, 2] - m[2, 0]),
            0.5 * (m[1, 0] - m[0, 1]),
        ]
    )


def exp_so3(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector phi [rad] (axis * angle), Rodrigues' formula."""
    phi = np.asarray(phi, dtype=float)
    angle = math.sqrt(float(phi @ phi))
    k = hat(phi)
    if angle < _SMALL_ANGLE_RAD:
        return np.eye(3) + k + 0.5 * (k @ k)
    return (
        np.eye(3) + (math.sin(angle) / angle) * k + ((1.0 - math.cos(angle)) / angle**2) * (k @ k)
    )


def log_so3(r: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of a rotation matrix, angle in [0, pi]; inverse of exp_so3."""
    cos_angle = min(max(0.5 * (float(np.trace(r)) - 1.0), -1.0), 1.0)
    angle = math.acos(cos_angle)
    if angle < _SMALL_ANGLE_RAD:
        return vee(r - r.T)
    if math.pi - angle < 1e-4:
        # Near a half turn sin(angle) vanishes: take the axis from the symmetric part.
        sym = 0.5 * (r + r.T) - cos_angle * np.eye(3)
        col = int(np.argmax(np.diag(sym)))
        axis = sym[:, col] / math.sqrt(max(sym[col, col], 1e-300))
        if float(np.dot(axis, vee(r - r.T))) < 0.0:
            axis = -axis
        return angle * axis / float(np.linalg.norm(axis))
    return (angle / (2.0 * math.sin(angle))) * np.array(
        [r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]
    )


def rot_z(yaw_rad: float) -> np.ndarray:
    """Rotation about the NED down axis by yaw [rad] (0 = north, clockwise seen from above)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(angle_rad: float) -> np.ndarray:
    """Rotation about the x axis by angle [rad]."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> np.ndarray:
    """Rotation about the y axis by angle [rad]."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def quat_to_rot(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z); the quaternion is normalised first."""
    q = np.asarray(q_wxyz, dtype=float)
    n = math.sqrt(float(q @ q))
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f"quaternion must be finite and non-zero, got {q.tolist()}")
    w, x, y, z = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rot_to_quat(r: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) with w >= 0 of a rotation matrix."""
    tr = float(np.trace(r))
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array(
            [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        )
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 1e-300))
        q = np.zeros(4)
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q /= math.sqrt(float(q @ q))
    return -q if q[0] < 0.0 else q


def shortest_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation taking unit vector a onto unit vector b.

    Defined for every pair except b == -a (the axis is then ambiguous): raises ValueError when
    the angle between them is within 1e-9 rad of pi.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    axis = cross3(a, b)
    dot = float(np.dot(a, b))
    if dot < 0.0:
        # Past 90 degrees 1 + a.b cancels catastrophically; compose a half turn about the same
        # axis (a -> -a) with the small rotation -a -> b, which is the same rotation, accurate.
        axis_norm = math.sqrt(float(axis @ axis))
        if axis_norm < 1e-9:
            raise ValueError("shortest_rotation: vectors are opposite, rotation axis undefined")
        n = axis / axis_norm
        half_turn = 2.0 * np.outer(n, n) - np.eye(3)
        return shortest_rotation(-a, b) @ half_turn
    return quat_to_rot(np.array([1.0 + dot, axis[0], axis[1], axis[2]]))


def yaw_of(r: np.ndarray) -> float:
    """Heading [rad] of the body x axis projected on the horizontal plane (0 = north, CW +)."""
    return math.atan2(float(r[1, 0]), float(r[0, 0]))


def is_rotation(r: np.ndarray, tol: float = 1e-9) -> bool:
    """True when r is 3x3, orthonormal within tol and has determinant +1."""
    r = np.asarray(r, dtype=float)
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        return False
    return bool(float(np.abs(r.T @ r - np.eye(3)).max()) <= tol and abs(det3(r) - 1.0) < tol)
