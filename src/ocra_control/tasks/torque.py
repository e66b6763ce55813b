"""Joint torque task: track desired torques on some (or all) actuated joints.

Residual over the selected joints ``k`` (block ``tau``)::

    tau[k] - tau_des[k]        [Nm]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import numpy.typing as npt

from ocra_utils import DuplicateNameError, as_vector

from .base import Task

if TYPE_CHECKING:
    from ..model import RobotModel

__all__ = ["TorqueTask"]


class TorqueTask(Task):
    """Keep the selected joint torques near ``tau_des`` (zero by default: torque minimisation)."""

    block: ClassVar[str] = "tau"
    type_name: ClassVar[str] = "torque"

    def __init__(
        self, name: str, joints: Sequence[str] | None = None, **kwargs: object
    ) -> None:
        super().__init__(name, **kwargs)  # type: ignore[arg-type]
        self._joint_request = None if joints is None else list(joints)
        self.joints: tuple[str, ...] = ()
        self._idx = np.zeros(0, dtype=int)
        self._tau_des = np.zeros(0)
        self._pending: np.ndarray | None = None

    def _bind(self, model: RobotModel) -> int:
        joints = model.joint_names if self._joint_request is None else self._joint_request
        if len(set(joints)) != len(joints):
            raise DuplicateNameError(f"task {self.name!r}: a joint is listed twice")
        self._idx = np.array([model.joint_index(j) for j in joints], dtype=int)
        self.joints = tuple(joints)
        self._tau_des = np.zeros(len(joints))
        return len(joints)

    def bind(self, model: RobotModel) -> None:
        super().bind(model)
        if self._pending is not None:
            self.set_desired(self._pending)
            self._pending = None

    def attach(self, A: np.ndarray, r: np.ndarray, w: np.ndarray) -> None:
        super().attach(A, r, w)
        A[:] = 0.0
        A[np.arange(self.dim), self._idx] = 1.0
        r[:] = self._tau_des

    def set_desired(self, tau: npt.ArrayLike) -> None:
        """Desired torques [Nm], one per selected joint (a scalar is broadcast)."""
        arr = np.asarray(tau, dtype=float)
        if self.model is None:
            self._pending = arr
            return
        if arr.ndim == 0:
            arr = np.full(self.dim, float(arr))
        self._tau_des = as_vector(arr, self.dim, f"task {self.name!r}: desired torque").copy()
        self.r[:] = self._tau_des

    @property
    def desired_torque(self) -> np.ndarray:
        """The target torques [Nm]."""
        return self._tau_des.copy()

    def update(self) -> None:
        """Rows and target are constant between :meth:`set_desired` calls."""

    def describe(self) -> dict[str, object]:
        out = super().describe()
        out["joints"] = list(self.joints)
        return out
