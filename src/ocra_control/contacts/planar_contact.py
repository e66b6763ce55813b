"""A rigid planar contact: several points of one frame (a sole), OCRA's contact set.

The force unknowns are one 3-D force per point (typically the 4 sole corners). The no-motion
condition is stated once for the whole frame, as 6 rows (the frame's full acceleration is
zero), which is what a flat foot means and avoids the 12 linearly dependent rows that four
point constraints on one rigid body would give (QP solvers such as quadprog reject those).

Point Jacobians, with ``r_i = R p_i`` the world offset of point ``p_i``::

    J_i = J_v - [r_i]x J_w          (stacked: J_c = 1_n (x) J_v - [r_1; ...; r_n]x J_w)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from ocra_utils import InvalidValueError, ShapeError

from ..tasks.base import MotionTask
from ..tasks.frame_tasks import PoseTask
from .base import Contact

__all__ = ["PlanarContact", "rectangle_corners"]


def rectangle_corners(
    length: float, width: float, center: Sequence[float] = (0.0, 0.0, 0.0)
) -> np.ndarray:
    """The 4 corners of a ``length`` (x) by ``width`` (y) rectangle around ``center`` [m]."""
    if not (length > 0 and width > 0):
        raise InvalidValueError(f"rectangle: expected length, width > 0, got {length}, {width}")
    cx, cy, cz = (float(c) for c in center)
    hl, hw = 0.5 * length, 0.5 * width
    return np.array(
        ((cx + hl, cy + hw, cz), (cx + hl, cy - hw, cz), (cx - hl, cy - hw, cz),
         (cx - hl, cy + hw, cz))
    )


class PlanarContact(Contact):
    """A flat contact of ``frame`` through ``points`` (in the frame, [m]), normal = frame +z.

    Args:
        points: (n, 3) contact points in the frame, n >= 3 non-collinear for a surface; see
            :func:`rectangle_corners`.
        Other arguments: see :class:`~ocra_control.contacts.base.Contact`.
    """

    type_name: ClassVar[str] = "planarcontact"

    def __init__(self, name: str, frame: str, points: npt.ArrayLike, **kwargs: object) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 1:
            raise ShapeError(
                f"contact {name!r}: points expected shape (n, 3) with n >= 1, got {pts.shape}"
            )
        if not np.all(np.isfinite(pts)):
            raise InvalidValueError(f"contact {name!r}: points must be finite")
        self.points = pts.copy()
        self._skews = np.zeros((3 * len(pts), 3))
        # [r]x = [[0, -z, y], [z, 0, -x], [-y, x, 0]]: flat positions and sources of +/- entries
        plus, src_p, minus, src_m = [], [], [], []
        for i in range(len(pts)):
            base = 9 * i
            x, y, z = 3 * i, 3 * i + 1, 3 * i + 2
            plus += [base + 2, base + 3, base + 7]
            src_p += [y, z, x]
            minus += [base + 1, base + 5, base + 6]
            src_m += [z, x, y]
        self._sk_plus, self._sk_src_plus = np.array(plus), np.array(src_p)
        self._sk_minus, self._sk_src_minus = np.array(minus), np.array(src_m)
        super().__init__(name, frame, **kwargs)  # type: ignore[arg-type]

    def _make_motion_task(self, kp: float, kd: float | None) -> MotionTask:
        return PoseTask(f"{self.name}/no_motion", self.frame, kp=kp, kd=kd)

    def point_offsets(self) -> np.ndarray:
        """The contact points in the frame, (n, 3)."""
        return self.points

    def _update_motion(self) -> None:
        m = self.motion
        if m.kp == 0.0 and m.kd == 0.0:  # the common case: J dv = -Jdot v, no servo
            c = self._frame
            self.A[:] = c.J
            np.negative(c.drift, out=self.r)
        else:
            m.update()

    def _update_forces(self) -> None:
        c = self._frame
        n = self.n_points
        world = (self.points @ c.R.T).ravel()  # world offsets r_i, flattened
        sk = self._skews.reshape(-1)  # stacked [r_i]x, filled through fixed index maps
        sk[self._sk_plus] = world[self._sk_src_plus]
        sk[self._sk_minus] = world[self._sk_src_minus]
        sk[self._sk_minus] *= -1.0
        Jc = self.Jc
        np.matmul(self._skews, c.J[3:], out=Jc)
        Jc3 = Jc.reshape(n, 3, -1)
        np.subtract(c.J[:3], Jc3, out=Jc3)
        self._write_friction(c.R)
