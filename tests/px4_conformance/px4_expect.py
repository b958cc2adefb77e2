"""gtest/PX4 matrix comparison semantics for the translated PX4 unit tests.

- `float_eq` is EXPECT_FLOAT_EQ: within 4 ULPs in single precision (both sides rounded to
  float32, as PX4 computes in float). Values below 1e-12 count as zero: our double
  arithmetic leaves ~1e-17 rounding residue where PX4's float code yields an exact 0.
- `near` is EXPECT_NEAR: |a - b| <= tol.
- `mat_eq` is EXPECT_EQ on matrix types: PX4's matrix operator== compares element-wise
  within 1e-4 (matrix::isEqual's default epsilon).
- `f32_eq` is EXPECT_EQ on plain floats: equal after rounding to float32.
"""

from __future__ import annotations

import math
import struct

MATRIX_EPS = 1e-4


def f32(x: float) -> float:
    """x rounded to single precision (a C float)."""
    return struct.unpack("f", struct.pack("f", x))[0]


_f32 = f32


def _ordered(x: float) -> int:
    i = struct.unpack("i", struct.pack("f", x))[0]
    return i if i >= 0 else -(i & 0x7FFFFFFF)


def float_eq(a: float, b: float, ulps: int = 4) -> bool:
    if math.isnan(a) or math.isnan(b):
        return False
    if abs(a) < 1e-12 and abs(b) < 1e-12:
        return True
    return abs(_ordered(_f32(a)) - _ordered(_f32(b))) <= ulps


def f32_eq(a: float, b: float) -> bool:
    return _f32(a) == _f32(b)


def near(a: float, b: float, tol: float) -> bool:
    return abs(a - b) <= tol


def mat_eq(a, b, eps: float = MATRIX_EPS) -> bool:
    a, b = list(a), list(b)
    return len(a) == len(b) and all(abs(x - y) <= eps for x, y in zip(a, b, strict=True))


def euler(q) -> tuple[float, float, float]:
    """PX4's Eulerf(Quatf): ZYX roll, pitch, yaw [rad] from (w, x, y, z)."""
    w, x, y, z = q
    # via the DCM, as matrix::Euler does
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (w * x + y * z)
    r22 = w * w - x * x - y * y + z * z
    r10 = 2.0 * (x * y + w * z)
    r00 = w * w + x * x - y * y - z * z
    theta = math.asin(max(-1.0, min(1.0, -r20)))
    if abs(theta - math.pi / 2) < 1e-3:
        r02 = 2.0 * (x * z + w * y)
        r12 = 2.0 * (y * z - w * x)
        return 0.0, theta, math.atan2(r12, r02)
    if abs(theta + math.pi / 2) < 1e-3:
        r02 = 2.0 * (x * z + w * y)
        r12 = 2.0 * (y * z - w * x)
        return 0.0, theta, math.atan2(-r12, -r02)
    return math.atan2(r21, r22), theta, math.atan2(r10, r00)


def dcm_z(q) -> tuple[float, float, float]:
    """Third column of the rotation matrix (body z in NED)."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z)
