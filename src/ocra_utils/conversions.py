"""Quaternion order conversions (and deprecated rotation helpers), conventions spelled out.

What this module is for: :func:`quat_xyzw_to_wxyz` and :func:`quat_wxyz_to_xyzw`, the
quaternion orders at the borders (Pinocchio's ``(x, y, z, w)`` inside; MuJoCo's ``qpos``,
OCRA's XML and the task-set specs use ``(w, x, y, z)``), which neither Pinocchio nor scipy
provides.

Deprecated: the other functions (quaternion products and slerp, SO(3) exp/log,
roll-pitch-yaw, homogeneous poses, ``skew``) duplicate Pinocchio (``pin.Quaternion``,
``pin.exp3``/``pin.log3``, ``pin.rpy``, ``pin.SE3``, ``pin.skew``) and scipy
(``scipy.spatial.transform.Rotation``), which the library uses. They still work, warn with a
:class:`DeprecationWarning` that names the replacement, and will be removed in a later
release. (This layer does not import Pinocchio, so they keep their numpy bodies until then.)

Conventions:

- **Quaternion order.** Pinocchio (and so this library, inside) stores a unit quaternion as
  ``(x, y, z, w)``; MuJoCo's ``qpos`` and OCRA's XML task sets use ``(w, x, y, z)``. Every
  function here that takes or returns a quaternion says which order in the argument name
  (``q_xyzw`` / ``q_wxyz``); the default order is ``(x, y, z, w)``. Convert at the border
  with :func:`quat_wxyz_to_xyzw` and :func:`quat_xyzw_to_wxyz`.
- **Hamilton product**, right-handed, active rotations: ``quat_to_matrix(q1 ⊗ q2) ==
  quat_to_matrix(q1) @ quat_to_matrix(q2)``, and ``R @ v`` rotates a vector ``v``.
- **Sign.** ``q`` and ``-q`` are the same rotation; :func:`matrix_to_quat` returns the one
  with ``w >= 0``.
- **Rotation vectors** (:func:`so3_log`, :func:`so3_exp`): ``w = θ a`` with ``a`` the unit
  axis and ``θ ∈ [0, π]`` the angle in radians, ``R = exp([w]×)``.
- **Roll-pitch-yaw** (:func:`rpy_to_matrix`): ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, the
  same as ``pinocchio.rpy.rpyToMatrix`` and URDF's ``rpy``.
- **Homogeneous pose** (:func:`pose_to_matrix`): ``T = [[R, p], [0, 1]]`` maps coordinates
  in the moving frame to coordinates in the reference frame: ``x_ref = R x + p``.

Every function checks the shapes of its arguments and raises
:class:`~ocra_utils.errors.ShapeError` (wrong shape) or
:class:`~ocra_utils.errors.InvalidValueError` (NaN/inf, zero-norm quaternion, matrix that is
not a rotation) with the argument name and what was expected. numpy only.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from .arrays import as_matrix, as_vector
from .errors import InvalidValueError

_F = TypeVar("_F", bound=Callable[..., Any])


def _deprecated(replacement: str) -> Callable[[_F], _F]:
    """Mark a function deprecated in favour of ``replacement`` (a DeprecationWarning)."""
    def wrap(func: _F) -> _F:
        message = (f"ocra_utils.conversions.{func.__name__} is deprecated and will be removed; "
                   f"use {replacement}")

        @functools.wraps(func)
        def inner(*args: Any, **kwargs: Any) -> Any:
            warnings.warn(message, DeprecationWarning, stacklevel=2)
            return func(*args, **kwargs)

        inner.__doc__ = f"Deprecated: use {replacement}.\n\n{func.__doc__ or ''}"
        return inner  # type: ignore[return-value]
    return wrap

__all__ = [
    "matrix_to_pose",
    "matrix_to_quat",
    "matrix_to_rpy",
    "pose_to_matrix",
    "quat_conjugate",
    "quat_multiply",
    "quat_normalize",
    "quat_slerp",
    "quat_to_matrix",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
    "rpy_to_matrix",
    "skew",
    "so3_exp",
    "so3_log",
]

_ZERO_NORM = 1e-12  # below this norm a quaternion has no direction
_ROTATION_ATOL = 1e-6  # default tolerance on ||R^T R - I||_max for "R is a rotation"


def _as_quat(q: npt.ArrayLike, name: str) -> np.ndarray:
    """``q`` as a unit 4-vector (same order as given); zero norm is an error."""
    arr = as_vector(q, 4, name)
    n = math.sqrt(float(arr @ arr))
    if n < _ZERO_NORM:
        raise InvalidValueError(f"{name}: expected a non-zero quaternion, got {arr.tolist()}")
    return arr / n


def _as_rotation(R: npt.ArrayLike, name: str, atol: float) -> np.ndarray:
    """``R`` as a 3x3 rotation matrix, checked orthonormal (to ``atol``) with det +1."""
    arr = as_matrix(R, (3, 3), name)
    err = float(np.max(np.abs(arr.T @ arr - np.eye(3))))
    if err > atol or np.linalg.det(arr) <= 0.0:
        raise InvalidValueError(
            f"{name}: expected a rotation matrix (R^T R = I to {atol:g}, det R = +1), "
            f"got max|R^T R - I| = {err:.3g}, det R = {np.linalg.det(arr):.6g}"
        )
    return arr


# --------------------------------------------------------------------------- quaternions


def quat_xyzw_to_wxyz(q_xyzw: npt.ArrayLike) -> np.ndarray:
    """Reorder a quaternion from Pinocchio's ``(x, y, z, w)`` to MuJoCo's ``(w, x, y, z)``."""
    q = as_vector(q_xyzw, 4, "q_xyzw")
    return np.array([q[3], q[0], q[1], q[2]])


def quat_wxyz_to_xyzw(q_wxyz: npt.ArrayLike) -> np.ndarray:
    """Reorder a quaternion from MuJoCo's ``(w, x, y, z)`` to Pinocchio's ``(x, y, z, w)``."""
    q = as_vector(q_wxyz, 4, "q_wxyz")
    return np.array([q[1], q[2], q[3], q[0]])


@_deprecated('q / numpy.linalg.norm(q), or pinocchio.Quaternion(...).normalized()')
def quat_normalize(q: npt.ArrayLike) -> np.ndarray:
    """Return ``q / ||q||`` (any order: the order is kept). A zero quaternion is an error."""
    return _as_quat(q, "q").copy()


@_deprecated('pinocchio.Quaternion(...).conjugate() or scipy Rotation.inv()')
def quat_conjugate(q_xyzw: npt.ArrayLike) -> np.ndarray:
    """Return the conjugate ``(-x, -y, -z, w)``, the inverse rotation of a unit quaternion."""
    q = as_vector(q_xyzw, 4, "q_xyzw")
    return np.array([-q[0], -q[1], -q[2], q[3]])


@_deprecated('pinocchio.Quaternion products (q1 * q2) or scipy Rotation composition')
def quat_multiply(q1_xyzw: npt.ArrayLike, q2_xyzw: npt.ArrayLike) -> np.ndarray:
    """Hamilton product ``q1 ⊗ q2`` in ``(x, y, z, w)`` order.

    With ``v = (x, y, z)``: ``w = w1 w2 - v1·v2`` and ``v = w1 v2 + w2 v1 + v1 × v2``, so
    that ``R(q1 ⊗ q2) = R(q1) R(q2)`` (apply ``q2`` first, then ``q1``).
    """
    a = as_vector(q1_xyzw, 4, "q1_xyzw")
    b = as_vector(q2_xyzw, 4, "q2_xyzw")
    v1, w1 = a[:3], a[3]
    v2, w2 = b[:3], b[3]
    out = np.empty(4)
    out[:3] = w1 * v2 + w2 * v1 + np.cross(v1, v2)
    out[3] = w1 * w2 - v1 @ v2
    return out


@_deprecated('scipy Rotation.from_quat(q).as_matrix() or pinocchio.Quaternion(...).matrix()')
def quat_to_matrix(q_xyzw: npt.ArrayLike) -> np.ndarray:
    """Rotation matrix of a quaternion in ``(x, y, z, w)`` order (normalized first).

    ``R = I + 2 w [v]× + 2 [v]×²`` with ``v = (x, y, z)``.
    """
    x, y, z, w = _as_quat(q_xyzw, "q_xyzw")
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.array(
        [
            [1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)],
            [2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)],
            [2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)],
        ]
    )


@_deprecated('pinocchio.Quaternion(R).coeffs() or scipy Rotation.from_matrix(R).as_quat()')
def matrix_to_quat(R: npt.ArrayLike, *, atol: float = _ROTATION_ATOL) -> np.ndarray:
    """Unit quaternion ``(x, y, z, w)`` with ``w >= 0`` of a rotation matrix.

    Shepperd's method: the component with the largest magnitude is computed from a square
    root of the diagonal, the other three from off-diagonal sums and differences divided by
    it, so there is no cancellation at any angle (in particular near ``π``).

    Raises:
        ShapeError: ``R`` is not 3x3.
        InvalidValueError: ``R`` is not a rotation (``R^T R = I`` to ``atol``, ``det R > 0``).
    """
    M = _as_rotation(R, "R", atol)
    m00, m01, m02 = M[0]
    m10, m11, m12 = M[1]
    m20, m21, m22 = M[2]
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)  # s = 4 w
        q = [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s]
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))  # s = 4 x
        q = [0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m11 - m00 - m22, 0.0))  # s = 4 y
        q = [(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 + m22 - m00 - m11, 0.0))  # s = 4 z
        q = [(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s]
    out = np.array(q)
    out /= math.sqrt(float(out @ out))
    if out[3] < 0.0:
        out = -out
    return out


@_deprecated('pinocchio.Quaternion.slerp or scipy.spatial.transform.Slerp')
def quat_slerp(q0_xyzw: npt.ArrayLike, q1_xyzw: npt.ArrayLike, s: float) -> np.ndarray:
    """Spherical linear interpolation from ``q0`` (``s = 0``) to ``q1`` (``s = 1``), xyzw order.

    Takes the shortest path (``q1`` is negated if ``q0·q1 < 0``) and turns at constant
    angular speed about a fixed axis: with ``Δ = q0* ⊗ q1 = (sin α · a, cos α)``,
    ``slerp(s) = q0 ⊗ (sin(s α) · a, cos(s α))``. Written this way it stays exact for tiny
    angles (no ``1/sin`` blow-up). Values of ``s`` outside ``[0, 1]`` extrapolate.
    """
    a = _as_quat(q0_xyzw, "q0_xyzw")
    b = _as_quat(q1_xyzw, "q1_xyzw")
    s = float(s)
    if not math.isfinite(s):
        raise InvalidValueError(f"s: expected a finite interpolation parameter, got {s}")
    if a @ b < 0.0:
        b = -b
    d = quat_multiply(quat_conjugate(a), b)  # relative rotation, d[3] >= 0
    n = math.sqrt(float(d[:3] @ d[:3]))  # = sin(alpha)
    alpha = math.atan2(n, d[3])  # half the rotation angle, in [0, pi/2]
    factor = s if n < _ZERO_NORM else math.sin(s * alpha) / n
    step = np.empty(4)
    step[:3] = factor * d[:3]
    step[3] = math.cos(s * alpha)
    out = quat_multiply(a, step)
    return out / math.sqrt(float(out @ out))


# --------------------------------------------------------------------------- SO(3)


@_deprecated('pinocchio.skew')
def skew(v: npt.ArrayLike) -> np.ndarray:
    """The 3x3 skew-symmetric matrix ``[v]×`` with ``[v]× u = v × u``."""
    x, y, z = as_vector(v, 3, "v")
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@_deprecated('pinocchio.exp3')
def so3_exp(w: npt.ArrayLike) -> np.ndarray:
    """Rotation matrix ``exp([w]×)`` of a rotation vector ``w = θ a`` (radians).

    Rodrigues: ``R = I + (sin θ / θ) [w]× + ((1 - cos θ) / θ²) [w]×²``, with the two
    coefficients written as ``sinc(θ)`` and ``sinc(θ/2)² / 2`` so that they are accurate for
    every ``θ``, including ``θ → 0`` (no cancellation) and ``θ`` near ``π``.
    """
    vec = as_vector(w, 3, "w")
    theta = math.sqrt(float(vec @ vec))
    a = float(np.sinc(theta / math.pi))  # sin(θ)/θ
    b = 0.5 * float(np.sinc(theta / (2.0 * math.pi))) ** 2  # (1 - cos θ)/θ²
    K = skew(vec)
    return np.eye(3) + a * K + b * (K @ K)


@_deprecated('pinocchio.log3')
def so3_log(R: npt.ArrayLike, *, atol: float = _ROTATION_ATOL) -> np.ndarray:
    """Rotation vector ``w = θ a`` (radians, ``θ ∈ [0, π]``) with ``exp([w]×) = R``.

    Goes through the quaternion ``(v, c) = (sin(θ/2) a, cos(θ/2))`` of :func:`matrix_to_quat`
    (``c >= 0``): ``θ = 2 atan2(|v|, c)``, ``w = (θ / |v|) v``. Shepperd's method keeps the
    quaternion accurate near ``π`` and ``atan2`` keeps the angle accurate near ``0`` and
    ``π``; at ``θ = π`` exactly, either of the two opposite vectors may come out.

    Raises:
        ShapeError: ``R`` is not 3x3.
        InvalidValueError: ``R`` is not a rotation (to ``atol``).
    """
    q = matrix_to_quat(R, atol=atol)
    v = q[:3]
    n = math.sqrt(float(v @ v))
    if n < 1e-8:
        # 2 atan2(n, c) / n = (2 / c) (1 - n² / (3 c²) + ...), c ≈ 1 here
        factor = 2.0 / q[3] * (1.0 - n * n / (3.0 * q[3] * q[3]))
    else:
        factor = 2.0 * math.atan2(n, q[3]) / n
    return factor * v


# --------------------------------------------------------------------------- angles, poses


@_deprecated('pinocchio.rpy.rpyToMatrix')
def rpy_to_matrix(rpy: npt.ArrayLike) -> np.ndarray:
    """Rotation matrix of roll-pitch-yaw angles ``(r, p, y)`` in radians.

    ``R = Rz(y) @ Ry(p) @ Rx(r)`` (rotate about the fixed x axis by roll, then the fixed y
    axis by pitch, then the fixed z axis by yaw), as URDF and ``pinocchio.rpy.rpyToMatrix``.
    """
    r, p, y = as_vector(rpy, 3, "rpy")
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@_deprecated('pinocchio.rpy.matrixToRpy')
def matrix_to_rpy(R: npt.ArrayLike, *, atol: float = _ROTATION_ATOL) -> np.ndarray:
    """Roll-pitch-yaw ``(r, p, y)`` (radians) of a rotation, the inverse of :func:`rpy_to_matrix`.

    Pitch is in ``[-π/2, π/2]``, roll and yaw in ``(-π, π]``. At gimbal lock (``|p| = π/2``)
    only ``r ∓ y`` is defined: yaw is set to 0 there.
    """
    M = _as_rotation(R, "R", atol)
    cp = math.hypot(M[0, 0], M[1, 0])
    p = math.atan2(-M[2, 0], cp)
    if cp > 1e-9:
        r = math.atan2(M[2, 1], M[2, 2])
        y = math.atan2(M[1, 0], M[0, 0])
    else:  # R = Ry(±π/2) Rx(r) with y = 0
        y = 0.0
        r = math.atan2(M[0, 1], M[1, 1]) if p > 0 else math.atan2(-M[0, 1], M[1, 1])
    return np.array([r, p, y])


@_deprecated('pinocchio.SE3(R, p).homogeneous')
def pose_to_matrix(p: npt.ArrayLike, q_xyzw: npt.ArrayLike) -> np.ndarray:
    """4x4 homogeneous matrix ``[[R(q), p], [0, 0, 0, 1]]`` of a position and an ``(x, y, z, w)``
    quaternion (metres; the quaternion is normalized first)."""
    pos = as_vector(p, 3, "p")
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(q_xyzw)
    T[:3, 3] = pos
    return T


@_deprecated('pinocchio.SE3(T)')
def matrix_to_pose(
    T: npt.ArrayLike, *, atol: float = _ROTATION_ATOL
) -> tuple[np.ndarray, np.ndarray]:
    """Position and ``(x, y, z, w)`` quaternion (``w >= 0``) of a 4x4 homogeneous matrix."""
    M = as_matrix(T, (4, 4), "T")
    if np.max(np.abs(M[3] - [0.0, 0.0, 0.0, 1.0])) > atol:
        raise InvalidValueError(f"T: expected a last row [0, 0, 0, 1], got {M[3].tolist()}")
    return M[:3, 3].copy(), matrix_to_quat(M[:3, :3], atol=atol)
