"""Small 3-D helpers for the per-cycle path (plain floats or compiled loops: numpy calls on
3-vectors cost more than the arithmetic)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ocra_utils import ShapeError


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for two 3-vectors."""
    ax, ay, az = a.tolist()
    bx, by, bz = b.tolist()
    return np.array((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx))


def skew(a: np.ndarray) -> np.ndarray:
    """The matrix ``[a]x`` with ``[a]x b = a x b``."""
    x, y, z = a.tolist()
    return np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))


_AXES = {"x": 0, "y": 1, "z": 2}


def parse_axes(axes: str | tuple[int, ...] | list[int], task: str) -> np.ndarray:
    """Axes as indices: ``"xyz"``, ``"xz"``, ``"XY"`` or ``(0, 2)``; at least one, no repeats."""
    if isinstance(axes, str):
        low = axes.lower()
        if low in ("", "none") or any(c not in _AXES for c in low):
            raise ShapeError(
                f"task {task!r}: axes must be a combination of x, y, z (like 'xyz' or 'xz'), "
                f"got {axes!r}"
            )
        idx = [_AXES[c] for c in low]
    else:
        idx = [int(i) for i in axes]
        if not idx or any(i not in (0, 1, 2) for i in idx):
            raise ShapeError(f"task {task!r}: axes must be indices among 0, 1, 2, got {axes!r}")
    if len(set(idx)) != len(idx):
        raise ShapeError(f"task {task!r}: axes must not repeat, got {axes!r}")
    return np.array(sorted(idx), dtype=int)


def axes_name(axes: np.ndarray) -> str:
    """Indices back to ``"xyz"``-style text."""
    return "".join("xyz"[i] for i in axes)


def point_terms(
    J: np.ndarray, velocity: np.ndarray, drift: np.ndarray, r: np.ndarray, out_J: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Kinematics of a point rigidly attached to a frame, at world offset ``r`` from its origin.

    With the frame's LOCAL_WORLD_ALIGNED Jacobian ``J = [J_v; J_w]``, twist ``[v; w]`` and
    classical drift ``[a_v; a_w]`` (at ``dv = 0``)::

        J_p     = J_v - [r]x J_w
        v_p     = v + w x r
        Jdot_p v = a_v + a_w x r + w x (w x r)

    ``J_p`` is written into ``out_J`` (3 x nv); returns ``(v_p, Jdot_p v)``.
    """
    np.matmul(skew(r), J[3:], out=out_J)
    np.subtract(J[:3], out_J, out=out_J)
    w = velocity[3:]
    wxr = cross(w, r)
    v_p = velocity[:3] + wxr
    a_p = drift[:3] + cross(drift[3:], r) + cross(w, wxr)
    return v_p, a_p


@njit(cache=True)
def rotation_error(R_des: np.ndarray, R: np.ndarray, out: np.ndarray) -> None:
    """``out = log(R_des R^T)``: the world rotation vector from ``R`` to ``R_des`` [rad].

    With ``M = R_des R^T``, angle ``theta = atan2(sin, cos)`` from ``vee(M - M^T) = 2 sin a``
    and ``tr M = 1 + 2 cos`` (accurate at small angles, unlike ``acos``). Below
    ``theta = pi - 0.1`` the axis comes from the antisymmetric part; nearer ``pi``, where that
    part vanishes, from the symmetric one, ``(M + M^T) / 2 - cos I = (1 - cos) a a^T``, with
    the sign that the antisymmetric part still gives. The angle is in ``[0, pi]``.
    """
    m = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            m[i, j] = R_des[i, 0] * R[j, 0] + R_des[i, 1] * R[j, 1] + R_des[i, 2] * R[j, 2]
    ax = m[2, 1] - m[1, 2]
    ay = m[0, 2] - m[2, 0]
    az = m[1, 0] - m[0, 1]
    s = 0.5 * math.sqrt(ax * ax + ay * ay + az * az)
    c = 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if theta < math.pi - 0.1:
        # theta / (2 sin theta); below 1e-4 rad its series (the next term, 7 theta^4 / 720,
        # is below 1e-18)
        k = 0.5 + theta * theta / 12.0 if theta < 1e-4 else 0.5 * theta / s
        out[0] = k * ax
        out[1] = k * ay
        out[2] = k * az
        return
    d = 1.0 - c  # in (1.99, 2]
    best = 0
    for i in range(1, 3):
        if m[i, i] > m[best, best]:
            best = i
    a = np.empty(3)
    a[best] = math.sqrt(max((m[best, best] - c) / d, 0.0))
    for j in range(3):
        if j != best:
            a[j] = 0.5 * (m[best, j] + m[j, best]) / (d * a[best])
    if a[0] * ax + a[1] * ay + a[2] * az < 0.0:
        theta = -theta
    out[0] = theta * a[0]
    out[1] = theta * a[1]
    out[2] = theta * a[2]
