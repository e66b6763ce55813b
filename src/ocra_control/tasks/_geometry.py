"""Small 3-D helpers for the per-cycle path (plain floats beat numpy calls on 3-vectors)."""

from __future__ import annotations

import numpy as np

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
