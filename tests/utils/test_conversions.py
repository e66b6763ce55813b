"""Tests of ocra_utils.conversions: conventions, round trips, known values, near-π accuracy."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest

from ocra_utils import InvalidValueError, ShapeError
from ocra_utils.conversions import (
    matrix_to_pose,
    matrix_to_quat,
    matrix_to_rpy,
    pose_to_matrix,
    quat_conjugate,
    quat_multiply,
    quat_normalize,
    quat_slerp,
    quat_to_matrix,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    rpy_to_matrix,
    skew,
    so3_exp,
    so3_log,
)

# the deprecated aliases keep their behaviour (their warnings: test_conversions_deprecated.py)
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

RNG = np.random.default_rng(20240611)


def random_quats(n: int) -> np.ndarray:
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_rotvecs(n: int, angle: float | None = None) -> np.ndarray:
    axes = RNG.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = RNG.uniform(0.0, math.pi, size=n) if angle is None else np.full(n, angle)
    return axes * angles[:, None]


def same_rotation(q1: np.ndarray, q2: np.ndarray, atol: float = 1e-12) -> bool:
    return min(np.abs(q1 - q2).max(), np.abs(q1 + q2).max()) < atol


# ---------------------------------------------------------------- orders and known values


def test_order_conversions_round_trip_and_values():
    q_xyzw = np.array([0.1, 0.2, 0.3, 0.9])
    q_wxyz = quat_xyzw_to_wxyz(q_xyzw)
    np.testing.assert_array_equal(q_wxyz, [0.9, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(quat_wxyz_to_xyzw(q_wxyz), q_xyzw)


def test_quat_to_matrix_known_values():
    h = math.sqrt(0.5)
    # 90 degrees about z maps x to y
    Rz = quat_to_matrix([0.0, 0.0, h, h])
    np.testing.assert_allclose(Rz, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    # 180 degrees about x
    np.testing.assert_allclose(quat_to_matrix([1, 0, 0, 0]), np.diag([1, -1, -1]), atol=1e-15)
    np.testing.assert_allclose(quat_to_matrix([0, 0, 0, 1]), np.eye(3), atol=0)
    # an unnormalized quaternion is normalized first
    np.testing.assert_allclose(quat_to_matrix([0.0, 0.0, 2.0, 2.0]), Rz, atol=1e-15)


def test_quat_to_matrix_agrees_with_pinocchio_xyzw():
    for q in random_quats(50):
        ref = pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()  # ctor is (w, x, y, z)
        np.testing.assert_allclose(quat_to_matrix(q), ref, atol=1e-14)
        assert same_rotation(pin.Quaternion(ref).coeffs(), q)  # coeffs() is (x, y, z, w)


def test_matrix_to_quat_round_trip_and_sign():
    for q in random_quats(200):
        out = matrix_to_quat(quat_to_matrix(q))
        assert out[3] >= 0.0
        assert abs(np.linalg.norm(out) - 1.0) < 1e-15
        assert same_rotation(out, q)
    # every Shepperd branch: near identity, and 180 degrees about each axis
    for q in ([0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0.6, 0.8, 0, 1e-9]):
        q = np.asarray(q, float) / np.linalg.norm(q)
        assert same_rotation(matrix_to_quat(quat_to_matrix(q)), q, atol=1e-12)


def test_quat_multiply_composes_rotations():
    for q1, q2 in zip(random_quats(30), random_quats(30), strict=True):
        np.testing.assert_allclose(
            quat_to_matrix(quat_multiply(q1, q2)),
            quat_to_matrix(q1) @ quat_to_matrix(q2),
            atol=1e-14,
        )
        np.testing.assert_allclose(quat_multiply(q1, quat_conjugate(q1)), [0, 0, 0, 1], atol=1e-15)


def test_quat_normalize():
    np.testing.assert_allclose(quat_normalize([0, 0, 3, 4]), [0, 0, 0.6, 0.8])
    with pytest.raises(InvalidValueError, match="non-zero"):
        quat_normalize([0, 0, 0, 0])


# ---------------------------------------------------------------- SO(3) exp and log


def test_skew_is_cross_product():
    v, u = RNG.normal(size=3), RNG.normal(size=3)
    np.testing.assert_allclose(skew(v) @ u, np.cross(v, u))
    np.testing.assert_allclose(skew(v), -skew(v).T)


def test_so3_exp_known_values_and_pinocchio():
    np.testing.assert_allclose(
        so3_exp([0, 0, math.pi / 2]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15
    )
    np.testing.assert_array_equal(so3_exp(np.zeros(3)), np.eye(3))
    for w in random_rotvecs(50):
        np.testing.assert_allclose(so3_exp(w), pin.exp3(w), atol=1e-14)


@pytest.mark.parametrize(
    "angle", [None, 0.0, 1e-14, 1e-9, 1e-6, 1e-3, 1.0, math.pi - 1e-3, math.pi - 1e-7]
)
def test_log_exp_inverse(angle):
    for w in random_rotvecs(40, angle):
        R = so3_exp(w)
        w_back = so3_log(R)
        np.testing.assert_allclose(w_back, w, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(so3_exp(w_back), R, atol=1e-14)


def test_log_small_angles_are_relatively_accurate():
    w = np.array([3e-10, -1e-10, 2e-10])
    np.testing.assert_allclose(so3_log(so3_exp(w)), w, rtol=1e-6)


def test_log_at_pi_gives_a_valid_vector():
    for w in random_rotvecs(40, math.pi):
        R = so3_exp(w)
        w_back = so3_log(R)
        assert abs(np.linalg.norm(w_back) - math.pi) < 1e-7
        np.testing.assert_allclose(so3_exp(w_back), R, atol=1e-12)
        # the axis is w's or its opposite
        assert min(np.abs(w_back - w).max(), np.abs(w_back + w).max()) < 1e-7


def test_log_agrees_with_pinocchio():
    for w in np.vstack([random_rotvecs(50), random_rotvecs(10, math.pi - 1e-5)]):
        R = pin.exp3(w)
        np.testing.assert_allclose(so3_log(R), pin.log3(R), atol=1e-9)


# ---------------------------------------------------------------- slerp


def test_slerp_endpoints_and_shortest_path():
    q0, q1 = random_quats(2)
    assert same_rotation(quat_slerp(q0, q1, 0.0), q0)
    assert same_rotation(quat_slerp(q0, q1, 1.0), q1)
    # q1 and -q1 are the same rotation: same path
    for s in (0.25, 0.5, 0.9):
        assert same_rotation(quat_slerp(q0, q1, s), quat_slerp(q0, -q1, s))
    # the path is the shortest: the halfway point is half the relative angle away
    half = quat_slerp(q0, q1, 0.5)
    full = np.linalg.norm(so3_log(quat_to_matrix(q0).T @ quat_to_matrix(q1)))
    halfway = np.linalg.norm(so3_log(quat_to_matrix(q0).T @ quat_to_matrix(half)))
    assert full <= math.pi + 1e-12
    assert abs(halfway - full / 2) < 1e-12


def test_slerp_constant_angular_speed_about_fixed_axis():
    q0, q1 = random_quats(2)
    s = np.linspace(0.0, 1.0, 21)
    Rs = [quat_to_matrix(quat_slerp(q0, q1, si)) for si in s]
    steps = np.array([so3_log(Ra.T @ Rb) for Ra, Rb in itertools.pairwise(Rs)])
    np.testing.assert_allclose(steps, np.broadcast_to(steps[0], steps.shape), atol=1e-12)
    total = so3_log(quat_to_matrix(q0).T @ quat_to_matrix(q1))
    np.testing.assert_allclose(steps[0] * 20, total, atol=1e-11)


def test_slerp_tiny_angle_is_exact():
    q0 = np.array([0.0, 0.0, 0.0, 1.0])
    q1 = np.array([0.0, 0.0, math.sin(1e-9), math.cos(1e-9)])
    np.testing.assert_allclose(quat_slerp(q0, q1, 0.5), [0, 0, math.sin(5e-10), 1.0], atol=1e-20)
    np.testing.assert_array_equal(quat_slerp(q0, q0, 0.3), q0)


# ---------------------------------------------------------------- rpy and poses


def test_rpy_matches_pinocchio_and_round_trips():
    for rpy in RNG.uniform(
        [-math.pi, -math.pi / 2, -math.pi], [math.pi, math.pi / 2, math.pi], size=(50, 3)
    ):
        R = rpy_to_matrix(rpy)
        np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(rpy), atol=1e-14)
        np.testing.assert_allclose(matrix_to_rpy(R), rpy, atol=1e-9)
    # gimbal lock: only the rotation is recovered
    for pitch in (math.pi / 2, -math.pi / 2):
        R = rpy_to_matrix([0.3, pitch, 0.2])
        np.testing.assert_allclose(rpy_to_matrix(matrix_to_rpy(R)), R, atol=1e-12)


def test_rpy_known_value():
    np.testing.assert_allclose(
        rpy_to_matrix([0, 0, math.pi / 2]), so3_exp([0, 0, math.pi / 2]), atol=1e-15
    )


def test_pose_to_matrix_and_back():
    p = np.array([1.0, -2.0, 0.5])
    q = random_quats(1)[0]
    T = pose_to_matrix(p, q)
    np.testing.assert_allclose(T[:3, :3], quat_to_matrix(q))
    np.testing.assert_array_equal(T[:3, 3], p)
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
    x = RNG.normal(size=3)
    np.testing.assert_allclose((T @ np.append(x, 1.0))[:3], quat_to_matrix(q) @ x + p)
    p2, q2 = matrix_to_pose(T)
    np.testing.assert_allclose(p2, p)
    assert same_rotation(q2, q)
    M = pin.XYZQUATToSE3(np.concatenate([p, q]))  # pinocchio's XYZQUAT is (x, y, z, w)
    np.testing.assert_allclose(T, M.homogeneous, atol=1e-14)


# ---------------------------------------------------------------- shape and value checks


@pytest.mark.parametrize(
    ("func", "args", "match"),
    [
        (quat_xyzw_to_wxyz, ([0, 0, 1],), r"q_xyzw: expected shape \(4,\)"),
        (quat_wxyz_to_xyzw, (np.zeros((2, 4)),), r"q_wxyz: expected shape \(4,\)"),
        (quat_to_matrix, ([1, 2],), r"q_xyzw: expected shape \(4,\)"),
        (quat_multiply, ([0, 0, 0, 1], [0, 0, 1]), r"q2_xyzw"),
        (matrix_to_quat, (np.eye(4),), r"R: expected shape \(3, 3\)"),
        (so3_log, (np.eye(2),), r"R: expected shape \(3, 3\)"),
        (so3_exp, ([1, 2],), r"w: expected shape \(3,\)"),
        (skew, ([1, 2, 3, 4],), r"v: expected shape \(3,\)"),
        (pose_to_matrix, ([0, 0], [0, 0, 0, 1]), r"p: expected shape \(3,\)"),
        (rpy_to_matrix, ([0, 0],), r"rpy: expected shape \(3,\)"),
        (quat_slerp, ([0, 0, 1], [0, 0, 0, 1], 0.5), r"q0_xyzw"),
    ],
)
def test_shape_errors_say_what_was_expected(func, args, match):
    with pytest.raises(ShapeError, match=match):
        func(*args)


def test_value_errors():
    with pytest.raises(InvalidValueError, match="rotation matrix"):
        matrix_to_quat(2.0 * np.eye(3))
    with pytest.raises(InvalidValueError, match="rotation matrix"):
        so3_log(np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(InvalidValueError, match="non-zero"):
        quat_to_matrix([0, 0, 0, 0])
    with pytest.raises(InvalidValueError, match="finite"):
        so3_exp([np.nan, 0, 0])
    with pytest.raises(InvalidValueError, match="finite"):
        quat_slerp([0, 0, 0, 1], [0, 0, 0, 1], float("inf"))
