"""What a solver returns: the primal solution and how it was obtained."""

from __future__ import annotations

import enum
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["QPSolution", "SolveStatus"]


class SolveStatus(enum.Enum):
    """Outcome of one QP solve."""

    SOLVED = "solved"
    INFEASIBLE = "infeasible"
    MAX_ITER = "max_iter"
    FAILED = "failed"  # numerical failure, backend exception, non-finite output

    @property
    def ok(self) -> bool:
        """True only for :attr:`SOLVED`."""
        return self is SolveStatus.SOLVED


class QPSolution:
    """One solve's outcome.

    Attributes:
        x: the primal solution (NaN-filled when the solve did not succeed).
        status: see :class:`SolveStatus`.
        iterations: backend iterations (active-set changes for active-set solvers), -1 if unknown.
        primal_residual: largest constraint violation at ``x`` (``inf`` on failure).
        solve_time: wall time of the backend call, seconds.
        objective: ``0.5 x^T H x + g^T x`` at ``x`` (``nan`` on failure).
        message: the backend's own words on failure, empty on success.
        y: multipliers of the equalities ``A x = b`` (``n_eq``), or ``None``.
        z: multipliers of the inequalities ``l <= C x <= u`` (``n_in``), or ``None``.
        z_box: multipliers of the bounds ``lb <= x <= ub`` (``n``), or ``None`` (also when
            the problem has no bounds).

    The duals are named and signed as qpsolvers names and signs them: at the solution
    ``H x + g + A^T y + C^T z + z_box = 0``, a multiplier is ``> 0`` where the upper side of
    its row or bound is active, ``< 0`` where the lower side is, and ``0`` where neither is.
    Every adapter of this package fills them on success (quadprog, DAQP and ProxQP return
    them; a qpsolvers backend when qpsolvers passes them on). A solution may compute them
    on first access (``duals_from``: a function returning ``(y, z, z_box)``), so that a
    control loop that never reads them does not pay for them.
    """

    __slots__ = ("_duals_from", "_y", "_z", "_z_box", "iterations", "message", "objective",
                 "primal_residual", "solve_time", "status", "x")

    def __init__(
        self, x: np.ndarray, status: SolveStatus, iterations: int = -1,
        primal_residual: float = float("inf"), solve_time: float = 0.0,
        objective: float = float("nan"), message: str = "", y: np.ndarray | None = None,
        z: np.ndarray | None = None, z_box: np.ndarray | None = None,
        duals_from: Callable[[], tuple[Any, Any, Any]] | None = None,
    ) -> None:
        self.x = x
        self.status = status
        self.iterations = iterations
        self.primal_residual = primal_residual
        self.solve_time = solve_time
        self.objective = objective
        self.message = message
        self._y, self._z, self._z_box = y, z, z_box
        self._duals_from = duals_from

    def _fill(self) -> None:
        source = self._duals_from
        if source is not None:
            self._duals_from = None
            self._y, self._z, self._z_box = source()

    @property
    def y(self) -> np.ndarray | None:
        """Multipliers of the equalities (see the class docstring)."""
        self._fill()
        return self._y

    @y.setter
    def y(self, value: np.ndarray | None) -> None:
        self._fill()
        self._y = value

    @property
    def z(self) -> np.ndarray | None:
        """Multipliers of the inequality rows (see the class docstring)."""
        self._fill()
        return self._z

    @z.setter
    def z(self, value: np.ndarray | None) -> None:
        self._fill()
        self._z = value

    @property
    def z_box(self) -> np.ndarray | None:
        """Multipliers of the bounds (see the class docstring)."""
        self._fill()
        return self._z_box

    @z_box.setter
    def z_box(self, value: np.ndarray | None) -> None:
        self._fill()
        self._z_box = value

    def __repr__(self) -> str:
        return (f"QPSolution(status={self.status}, iterations={self.iterations}, "
                f"primal_residual={self.primal_residual:.3g}, objective={self.objective:.6g}, "
                f"message={self.message!r})")

    def dual_residual(self, problem: object) -> float:
        """``max |H x + g + A^T y + C^T z + z_box|`` (``inf`` without duals or on failure)."""
        if not self.ok or self.y is None or self.z is None:
            return float("inf")
        p = problem
        r = p.H.dot(self.x) + p.g  # type: ignore[attr-defined]
        if self.y.shape[0]:
            r += p.A.T.dot(self.y)  # type: ignore[attr-defined]
        if self.z.shape[0]:
            r += p.C.T.dot(self.z)  # type: ignore[attr-defined]
        if self.z_box is not None:
            r += self.z_box
        return float(np.abs(r).max()) if r.shape[0] else 0.0

    @property
    def ok(self) -> bool:
        """True when the solve succeeded and ``x`` is usable."""
        return self.status.ok
