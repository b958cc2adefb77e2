"""SO(3) helpers of the pure controllers: the maps invert each other, rotations stay rotations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from contract.so3 import (
    exp_so3,
    hat,
    is_rotation,
    log_so3,
    quat_to_rot,
    rot_to_quat,
    rot_x,
    rot_y,
    rot_z,
    shortest_rotation,
    vee,
    yaw_of,
)

finite = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)


@given(vec3, vec3)
def test_hat_is_the_cross_product_and_vee_inverts_it(a: np.ndarray, b: np.ndarray) -> None:
    assert np.allclose(hat(a) @ b, np.cross(a, b), atol=1e-9)
    assert np.allclose(vee(hat(a)), a)


@settings(max_examples=300)
@given(
    st.tuples(finite, finite, finite).filter(lambda v: np.linalg.norm(v) > 1e-3),
    st.floats(min_value=0.0, max_value=math.pi, allow_nan=False),
)
def test_log_inverts_exp_for_angles_up_to_pi(axis: tuple, angle: float) -> None:
    u = np.array(axis) / np.linalg.norm(axis)
    r = exp_so3(angle * u)
    assert is_rotation(r)
    phi = log_so3(r)
    if angle < math.pi - 1e-6:
        assert np.allclose(phi, angle * u, atol=1e-6)
    else:  # a half turn about u is also one about -u
        assert np.allclose(exp_so3(phi), r, atol=1e-6)


@given(st.tuples(finite, finite, finite, finite).filter(lambda q: np.linalg.norm(q) > 1e-3))
def test_quaternion_round_trip(q: tuple) -> None:
    r = quat_to_rot(np.array(q))
    assert is_rotation(r)
    assert np.allclose(quat_to_rot(rot_to_quat(r)), r, atol=1e-9)
    assert rot_to_quat(r)[0] >= 0.0


def test_quaternion_convention_rotates_body_into_ned() -> None:
    # 90 deg yaw (w, x, y, z) = (cos 45, 0, 0, sin 45): body x points east.
    r = quat_to_rot(np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]))
    assert np.allclose(r @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert yaw_of(r) == pytest.approx(math.pi / 2)
    assert np.allclose(rot_z(0.3) @ rot_y(0.2) @ rot_x(0.1), exp_so3([0, 0, 0.3]) @
                       exp_so3([0, 0.2, 0]) @ exp_so3([0.1, 0, 0]))  # fmt: skip


def test_zero_quaternion_is_rejected() -> None:
    with pytest.raises(ValueError, match="quaternion"):
        quat_to_rot(np.zeros(4))


unit = (
    st.tuples(finite, finite, finite)
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(lambda v: np.array(v) / np.linalg.norm(v))
)


@settings(max_examples=300)
@given(unit, unit)
# 1.06e-6 rad from opposite: outside the 1e-9 rad the function refuses, so it must be exact
@example(np.array([1.0, 0.0, 0.0]),
         np.array([-1.0, 0.0, 1.0585502e-06]) / math.hypot(1.0, 1.0585502e-06))
def test_shortest_rotation_maps_a_onto_b(a: np.ndarray, b: np.ndarray) -> None:
    # refused exactly where documented: opposite within 1e-9 rad (|a x b| < 1e-9, a.b < 0)
    if float(np.dot(a, b)) < 0.0 and float(np.linalg.norm(np.cross(a, b))) < 1e-9:
        with pytest.raises(ValueError, match="opposite"):
            shortest_rotation(a, b)
        return
    r = shortest_rotation(a, b)
    assert is_rotation(r)
    assert np.allclose(r @ a, b, atol=1e-8)
    # Smallest: the rotation angle equals the angle between a and b.
    angle = math.acos(min(max(float(np.dot(a, b)), -1.0), 1.0))
    assert float(np.linalg.norm(log_so3(r))) == pytest.approx(angle, abs=1e-6)


def test_shortest_rotation_near_opposite_stays_orthonormal() -> None:
    a = np.array([0.0, 0.0, 1.0])
    for eps in (1e-3, 1e-6, 1e-8):
        b = np.array([eps, 0.0, -1.0])
        b /= np.linalg.norm(b)
        r = shortest_rotation(a, b)
        assert is_rotation(r)
        assert np.allclose(r @ a, b, atol=1e-8)
    with pytest.raises(ValueError):
        shortest_rotation(a, -a)


def test_is_rotation_rejects_reflections_and_garbage() -> None:
    assert is_rotation(np.eye(3))
    assert not is_rotation(np.diag([1.0, 1.0, -1.0]))
    assert not is_rotation(2.0 * np.eye(3))
    assert not is_rotation(np.full((3, 3), np.nan))
    assert not is_rotation(np.eye(2))
