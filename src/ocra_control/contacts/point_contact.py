"""A single contact point (OCRA's ``pointcontact``)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ocra_utils import as_vector

from ..tasks._geometry import point_terms
from ..tasks.base import MotionTask
from ..tasks.position import PositionTask
from .base import Contact

__all__ = ["PointContact"]


class PointContact(Contact):
    """One contact point at ``offset`` in ``frame``, with 3 force unknowns.

    Args:
        offset: the point in the frame [m], or an SE3 whose rotation also turns the contact
            frame (the normal is the +z axis of ``frame * offset``).
        Other arguments: see :class:`~ocra_control.contacts.base.Contact`.

    Its no-motion rows are the 3 linear rows of the point (a hard point contact fixes the
    point, not the body's rotation about it).
    """

    type_name: ClassVar[str] = "pointcontact"

    def __init__(
        self, name: str, frame: str, *, offset: npt.ArrayLike | pin.SE3 | None = None,
        **kwargs: object,
    ) -> None:
        if isinstance(offset, pin.SE3):
            self.offset = offset.translation.copy()
            self.offset_rotation = offset.rotation.copy()
        else:
            self.offset = np.zeros(3) if offset is None else as_vector(
                offset, 3, f"contact {name!r}: offset").copy()
            self.offset_rotation = np.eye(3)
        super().__init__(name, frame, **kwargs)  # type: ignore[arg-type]

    def _make_motion_task(self, kp: float, kd: float | None) -> MotionTask:
        return PositionTask(f"{self.name}/no_motion", self.frame, offset=self.offset, kp=kp, kd=kd)

    def point_offsets(self) -> np.ndarray:
        """The single point, at the origin of the contact frame."""
        return np.zeros((1, 3))

    def contact_rotation(self) -> np.ndarray:
        """World orientation of ``frame * offset``."""
        return self._frame.R @ self.offset_rotation

    def _update_forces(self) -> None:
        c = self._frame
        point_terms(c.J, c.velocity, c.drift, c.R @ self.offset, self.Jc)
        self._write_friction(self.contact_rotation())

    def describe(self) -> dict[str, object]:
        out = super().describe()
        out["offset"] = self.offset.tolist()
        return out
