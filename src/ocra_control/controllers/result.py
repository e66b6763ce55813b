"""What a controller cycle returns."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ControllerResult", "ControllerStatus"]


class ControllerStatus(enum.Enum):
    """Outcome of one controller cycle.

    ``OK``: the QP was solved and its solution meets every hard constraint to the
    controller's ``hard_tolerance``; ``tau`` is its torque. ``FALLBACK``: the QP failed (infeasible,
    numerical failure, non-finite output); ``tau`` is the safe fallback torque (see
    :meth:`~ocra_control.controllers.base.WholeBodyController.fallback_torque`), always finite
    and within the torque limits.
    """

    OK = "ok"
    FALLBACK = "fallback"


@dataclass
class ControllerResult:
    """Everything a caller wants after a cycle.

    Attributes:
        tau: actuated joint torques [Nm] (na), finite and within limits.
        dv: generalised accelerations of the solution (nv); zeros on fallback.
        contact_forces: per contact name, the (n_points, 3) world-aligned forces the
            environment applies on the robot [N]; zeros on fallback.
        status: :class:`ControllerStatus`.
        message: why a fallback happened, empty when OK.
        eom_residual: relative residual of the equations of motion,
            ``||M dv + h - S^T tau - J_c^T f||_inf / max(1, ||M dv||, ||h||, ||S^T tau||,
            ||J_c^T f||)`` (infinity norms); ``nan`` on fallback.
        timings: seconds per phase: ``model`` (the last ``RobotModel.update``), ``tasks``,
            ``assembly``, ``solve``, ``total`` (all but ``model``), plus per-level entries
            for hierarchical controllers.
        iterations: QP solver iterations (summed over levels).
        primal_residual: largest constraint violation reported for the QP solution.
        level_residuals: hierarchical controllers only: per level, the weighted task
            residual norm reached.
        constraint_violation: the largest hard-constraint violation of the accepted
            solution, relative to the row's magnitudes (see
            :meth:`ocra_optim.QPProblem.relative_violation`); never above the controller's
            ``hard_tolerance`` when OK; ``nan`` on fallback.
    """

    tau: np.ndarray
    dv: np.ndarray
    contact_forces: dict[str, np.ndarray]
    status: ControllerStatus
    message: str = ""
    timings: dict[str, float] = field(default_factory=dict)
    iterations: int = -1
    primal_residual: float = float("nan")
    level_residuals: list[float] = field(default_factory=list)
    constraint_violation: float = float("nan")
    eom_terms: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int] | None = field(
        default=None, repr=False
    )
    _eom: float | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        """True when the QP was solved (no fallback)."""
        return self.status is ControllerStatus.OK

    @property
    def eom_residual(self) -> float:
        """Relative residual of the equations of motion (computed on first access).

        ``eom_terms`` holds snapshots ``(M, h, J_c, f, nb)`` of the cycle's dynamics, so the
        value is that of the cycle that produced this result.
        """
        if self._eom is None:
            if self.eom_terms is None:
                self._eom = float("nan")
            else:
                M, h, Jc, f, nb = self.eom_terms
                Mdv = M @ self.dv
                Jtf = Jc.T @ f if f.size else np.zeros_like(h)
                res = Mdv + h - Jtf
                res[nb:] -= self.tau
                scale = max(1.0, float(np.abs(Mdv).max()), float(np.abs(h).max()),
                            float(np.abs(self.tau).max(initial=0.0)), float(np.abs(Jtf).max()))
                self._eom = float(np.abs(res).max()) / scale
        return self._eom
