"""What a solver returns: the primal solution and how it was obtained."""

from __future__ import annotations

import enum
from dataclasses import dataclass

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


@dataclass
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
    """

    x: np.ndarray
    status: SolveStatus
    iterations: int = -1
    primal_residual: float = float("inf")
    solve_time: float = 0.0
    objective: float = float("nan")
    message: str = ""

    @property
    def ok(self) -> bool:
        """True when the solve succeeded and ``x`` is usable."""
        return self.status.ok
