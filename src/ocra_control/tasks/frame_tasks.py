"""Tasks on a frame of the robot: position of a point, orientation, full pose.

The controlled point is ``p = p_F + R_F o`` with ``o`` an offset in the frame ``F`` [m]; the
controlled orientation is ``R = R_F R_o`` with ``R_o`` a constant offset rotation. Every row is
world-aligned (LOCAL_WORLD_ALIGNED): linear rows are world-frame accelerations of ``p``
[m/s^2], angular rows world-frame angular accelerations [rad/s^2].

Errors, from current to desired:

* position: ``e_p = p_des - p`` (world axes, selectable),
* orientation: ``e_R = log(R_des R^T)`` (world axes; the rotation vector that takes the
  current orientation to the desired one),
* pose: ``[e_p; e_R]``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ocra_utils import InvalidValueError, ShapeError, as_vector

from ._geometry import axes_name, parse_axes, point_terms
from .base import MotionTask

if TYPE_CHECKING:
    from ..model import RobotModel

__all__ = ["OrientationTask", "PoseTask", "PositionTask"]


def _as_rotation(value: object, what: str) -> np.ndarray:
    """A rotation from a 3x3 matrix, a pin.SE3 (its rotation) or a quaternion (x, y, z, w)."""
    if isinstance(value, pin.SE3):
        return value.rotation.copy()
    if isinstance(value, pin.Quaternion):
        return value.toRotationMatrix()
    arr = np.asarray(value, dtype=float)
    if arr.shape == (4,):
        n = np.linalg.norm(arr)
        if not np.isfinite(n) or n < 1e-9:
            raise InvalidValueError(f"{what}: expected a unit quaternion (x, y, z, w), got {arr}")
        return pin.Quaternion(arr / n).toRotationMatrix()
    if arr.shape == (3, 3):
        if not np.all(np.isfinite(arr)) or np.abs(arr @ arr.T - np.eye(3)).max() > 1e-6:
            raise InvalidValueError(f"{what}: expected a rotation matrix (orthonormal)")
        return arr.copy()
    raise ShapeError(f"{what}: expected a 3x3 rotation, a quaternion (x, y, z, w) or an SE3")


class _FrameTask(MotionTask):
    """Common part: the frame, the point offset and rotation offset."""

    def __init__(
        self,
        name: str,
        frame: str,
        *,
        offset: npt.ArrayLike | pin.SE3 | None = None,
        **kwargs: object,
    ) -> None:
        super().__init__(name, **kwargs)  # type: ignore[arg-type]
        if not isinstance(frame, str):
            raise InvalidValueError(f"task {name!r}: frame must be a name, got {frame!r}")
        self.frame = frame
        if isinstance(offset, pin.SE3):
            self.offset = offset.translation.copy()
            self.offset_rotation = offset.rotation.copy()
        else:
            self.offset = (
                np.zeros(3) if offset is None
                else as_vector(offset, 3, f"task {name!r}: offset").copy()
            )
            self.offset_rotation = np.eye(3)
        self._has_rot_offset = not np.allclose(self.offset_rotation, np.eye(3))
        self._has_offset = bool(np.any(self.offset != 0.0))
        self._cache = None
        self._v_des6 = np.zeros(6)
        self._a_des6 = np.zeros(6)

    def _bind_frame(self, model: RobotModel) -> None:
        self._cache = model.track_frame(self.frame)

    def _point(self) -> tuple[np.ndarray, np.ndarray]:
        """World position of the point and its world offset from the frame origin."""
        c = self._cache
        r = c.R @ self.offset
        return c.p + r, r

    def _rotation(self) -> np.ndarray:
        c = self._cache
        return c.R @ self.offset_rotation if self._has_rot_offset else c.R

    def current_placement(self) -> pin.SE3:
        """World placement of the controlled point/orientation at the model's state."""
        self._require_model()
        p, _ = self._point()
        return pin.SE3(self._rotation().copy(), p)

    def _set_rates(self, velocity: npt.ArrayLike | None, acceleration: npt.ArrayLike | None,
                   size: int) -> tuple[np.ndarray, np.ndarray]:
        v = np.zeros(size) if velocity is None else as_vector(
            velocity, size, f"task {self.name!r}: desired velocity").copy()
        a = np.zeros(size) if acceleration is None else as_vector(
            acceleration, size, f"task {self.name!r}: desired acceleration").copy()
        return v, a

    def describe(self) -> dict[str, object]:
        out = super().describe()
        out["frame"] = self.frame
        out["offset"] = self.offset.tolist()
        return out


class PositionTask(_FrameTask):
    """Position of a point of a frame, along selectable world axes (OCRA's ``cartesian``)."""

    type_name: ClassVar[str] = "cartesian"

    def __init__(self, name: str, frame: str, *, axes: str = "xyz", **kwargs: object) -> None:
        super().__init__(name, frame, **kwargs)  # type: ignore[arg-type]
        self.axes = parse_axes(axes, name)
        self._all = len(self.axes) == 3
        self._p_des: np.ndarray | None = None
        self._v_des = np.zeros(3)
        self._J3 = np.zeros((3, 0))

    def _bind(self, model: RobotModel) -> int:
        self._bind_frame(model)
        self._J3 = np.zeros((3, model.nv))
        return len(self.axes)

    def set_desired(
        self,
        position: npt.ArrayLike | pin.SE3 | None = None,
        velocity: npt.ArrayLike | None = None,
        acceleration: npt.ArrayLike | None = None,
    ) -> None:
        """Desired world position [m] (or an SE3: its translation), velocity, acceleration."""
        if position is not None:
            if isinstance(position, pin.SE3):
                position = position.translation
            self._p_des = as_vector(position, 3, f"task {self.name!r}: desired position").copy()
        vel = None if velocity is None else np.asarray(velocity, dtype=float)
        acc = None if acceleration is None else np.asarray(acceleration, dtype=float)
        if vel is not None and vel.shape == (6,):
            vel = vel[:3]
        if acc is not None and acc.shape == (6,):
            acc = acc[:3]
        self._v_des, a3 = self._set_rates(vel, acc, 3)
        self.a_ref = a3[self.axes]

    @property
    def desired_position(self) -> np.ndarray | None:
        """The target position (``None`` until set or first updated)."""
        return None if self._p_des is None else self._p_des.copy()

    def current_position(self) -> np.ndarray:
        """World position of the controlled point [m]."""
        self._require_model()
        return self._point()[0]

    def update(self) -> None:
        if self._has_offset or not self._all or not self._scalar_gains():
            super().update()
            return
        c = self._cache  # the frame origin along x, y, z: plain-float servo
        self.A[...] = c.J[:3]
        p = c.p
        if self._p_des is None:
            self._p_des = p.copy()
        px, py, pz = p.tolist()
        qx, qy, qz = self._p_des.tolist()
        v = c.velocity.tolist()
        w = self._v_des.tolist()
        a = c.drift.tolist()
        self._finish3(qx - px, qy - py, qz - pz, w[0] - v[0], w[1] - v[1], w[2] - v[2],
                      a[0], a[1], a[2])

    def _compute(self) -> None:
        c = self._cache
        if self._has_offset:
            p, r = self._point()
            v_p, a_p = point_terms(c.J, c.velocity, c.drift, r, self._J3)
            J3 = self._J3
        else:  # the frame origin itself
            p, v_p, a_p, J3 = c.p, c.velocity[:3], c.drift[:3], c.J[:3]
        if self._p_des is None:
            self._p_des = p.copy()
        if self._all:
            self.A[:] = J3
            self.drift[:] = a_p
            np.subtract(self._p_des, p, out=self.e)
            np.subtract(self._v_des, v_p, out=self.de)
        else:
            ax = self.axes
            self.A[:] = J3[ax]
            self.drift[:] = a_p[ax]
            self.e[:] = (self._p_des - p)[ax]
            self.de[:] = (self._v_des - v_p)[ax]

    def describe(self) -> dict[str, object]:
        out = super().describe()
        out["axes"] = axes_name(self.axes)
        return out


class OrientationTask(_FrameTask):
    """Orientation of a frame (3 angular rows, world-aligned)."""

    type_name: ClassVar[str] = "orientation"

    def __init__(self, name: str, frame: str, **kwargs: object) -> None:
        super().__init__(name, frame, **kwargs)  # type: ignore[arg-type]
        self._R_des: np.ndarray | None = None
        self._w_des = np.zeros(3)

    def _bind(self, model: RobotModel) -> int:
        self._bind_frame(model)
        return 3

    def set_desired(
        self,
        orientation: object = None,
        velocity: npt.ArrayLike | None = None,
        acceleration: npt.ArrayLike | None = None,
    ) -> None:
        """Desired orientation (3x3, quaternion x y z w, or SE3), angular velocity/acceleration.

        Angular rates are world-frame [rad/s], [rad/s^2]; 6-vectors [linear; angular] are
        accepted too (their angular part is used).
        """
        if orientation is not None:
            self._R_des = _as_rotation(orientation, f"task {self.name!r}: desired orientation")
        vel = None if velocity is None else np.asarray(velocity, dtype=float)
        acc = None if acceleration is None else np.asarray(acceleration, dtype=float)
        if vel is not None and vel.shape == (6,):
            vel = vel[3:]
        if acc is not None and acc.shape == (6,):
            acc = acc[3:]
        self._w_des, self.a_ref = self._set_rates(vel, acc, 3)

    @property
    def desired_orientation(self) -> np.ndarray | None:
        """The target rotation matrix (``None`` until set or first updated)."""
        return None if self._R_des is None else self._R_des.copy()

    def update(self) -> None:
        if not self._scalar_gains():
            super().update()
            return
        c = self._cache
        R = self._rotation()
        if self._R_des is None:
            self._R_des = R.copy()
        self.A[...] = c.J[3:]
        e = pin.log3(self._R_des.dot(R.T)).tolist()
        v = c.velocity.tolist()
        w = self._w_des.tolist()
        a = c.drift.tolist()
        self._finish3(e[0], e[1], e[2], w[0] - v[3], w[1] - v[4], w[2] - v[5],
                      a[3], a[4], a[5])

    def _compute(self) -> None:
        c = self._cache
        R = self._rotation()
        if self._R_des is None:
            self._R_des = R.copy()
        self.A[:] = c.J[3:]
        self.drift[:] = c.drift[3:]
        self.e[:] = pin.log3(self._R_des @ R.T)
        np.subtract(self._w_des, c.velocity[3:], out=self.de)


class PoseTask(_FrameTask):
    """Position (selectable axes) and orientation of a frame: rows ``[linear; angular]``."""

    type_name: ClassVar[str] = "pose"

    def __init__(self, name: str, frame: str, *, axes: str = "xyz", **kwargs: object) -> None:
        super().__init__(name, frame, **kwargs)  # type: ignore[arg-type]
        self.axes = parse_axes(axes, name)
        self._rows = np.concatenate([self.axes, np.arange(3, 6)])
        self._all = len(self.axes) == 3
        self._p_des: np.ndarray | None = None
        self._R_des: np.ndarray | None = None
        self._J6 = np.zeros((6, 0))
        self._e6 = np.zeros(6)
        self._de6 = np.zeros(6)
        self._d6 = np.zeros(6)
        self._a6 = np.zeros(6)

    def _bind(self, model: RobotModel) -> int:
        self._bind_frame(model)
        self._J6 = np.zeros((6, model.nv))
        return len(self._rows)

    def set_desired(
        self,
        pose: pin.SE3 | None = None,
        velocity: npt.ArrayLike | None = None,
        acceleration: npt.ArrayLike | None = None,
    ) -> None:
        """Desired pose (SE3, world), twist and acceleration ``[linear; angular]``.

        Rates are world-aligned: [m/s, rad/s] and [m/s^2, rad/s^2].
        """
        if pose is not None:
            if not isinstance(pose, pin.SE3):
                raise ShapeError(f"task {self.name!r}: desired pose must be a pinocchio.SE3")
            self._p_des = as_vector(pose.translation, 3, f"task {self.name!r}: position").copy()
            self._R_des = _as_rotation(pose.rotation, f"task {self.name!r}: orientation")
        self._v_des6, self._a6 = self._set_rates(velocity, acceleration, 6)
        self.a_ref = self._a6[self._rows]

    @property
    def desired_pose(self) -> pin.SE3 | None:
        """The target placement (``None`` until set or first updated)."""
        if self._p_des is None or self._R_des is None:
            return None
        return pin.SE3(self._R_des.copy(), self._p_des.copy())

    def _compute(self) -> None:
        c = self._cache
        p, r = self._point()
        R = self._rotation()
        if self._p_des is None:
            self._p_des = p.copy()
            self._R_des = R.copy()
        J6, e6, de6, d6 = self._J6, self._e6, self._de6, self._d6
        v_p, a_p = point_terms(c.J, c.velocity, c.drift, r, J6[:3])
        J6[3:] = c.J[3:]
        d6[:3] = a_p
        d6[3:] = c.drift[3:]
        e6[:3] = self._p_des - p
        e6[3:] = pin.log3(self._R_des @ R.T)
        de6[:3] = self._v_des6[:3] - v_p
        de6[3:] = self._v_des6[3:] - c.velocity[3:]
        if self._all:
            self.A[:] = J6
            self.drift[:] = d6
            self.e[:] = e6
            self.de[:] = de6
        else:
            rows = self._rows
            self.A[:] = J6[rows]
            self.drift[:] = d6[rows]
            self.e[:] = e6[rows]
            self.de[:] = de6[rows]

    def describe(self) -> dict[str, object]:
        out = super().describe()
        out["axes"] = axes_name(self.axes)
        return out
