"""Pose of a frame: position of a point (selectable axes) and orientation.

Rows ``[linear; angular]``, world-aligned; error ``[p_des - p; log(R_des R^T)]``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ocra_utils import ShapeError, as_vector

from ._geometry import axes_name, parse_axes, point_terms, rotation_error
from .frame_task import FrameTask, as_rotation

if TYPE_CHECKING:
    from ..model import RobotModel

__all__ = ["PoseTask"]


class PoseTask(FrameTask):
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
        self._v_des6 = np.zeros(6)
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
            p_des = as_vector(pose.translation, 3, f"task {self.name!r}: position").copy()
            self._R_des = as_rotation(pose.rotation, f"task {self.name!r}: orientation")
            self._p_des = p_des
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
        rotation_error(self._R_des, R, e6[3:])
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
