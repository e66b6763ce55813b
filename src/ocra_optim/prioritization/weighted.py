"""Weighted prioritization (WOCRA's): every task row in one cost.

.. math::

    \\min_x \\; \\tfrac12 x^T H x + g^T x + \\sum_i \\tfrac12 \\| A_i x - r_i \\|^2_{W_i}
    \\quad \\text{s.t. the hard constraints}

Priorities are soft: only the relative weights decide how conflicting rows trade off. One
stage: the hard equalities are eliminated (``x = x0 + Z y``), then the unconstrained
minimiser is tried and the QP solved only when it violates an inequality.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

from ._engine import reduced_cost
from .base import PrioritizationStrategy
from .problem import PrioritizedProblem, PrioritizedSolution, Rows

__all__ = ["WeightedStrategy"]


class WeightedStrategy(PrioritizationStrategy):
    """All task rows in one weighted least-squares cost (see the module documentation).

    Deprecated: nothing in the library uses it (:class:`~ocra_control.WocraController` solves
    its one QP through :class:`~ocra_optim.WorkingSetSolver`); a one-level
    :class:`~ocra_optim.prioritization.HierarchicalStrategy` solves the same problem. It is
    kept, warning, for one release because ``ocra_optim`` exports it.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        warnings.warn("WeightedStrategy is deprecated: use HierarchicalStrategy with one "
                      "level (or WocraController)", DeprecationWarning, stacklevel=2)
        super().__init__(*args, **kwargs)

    def solve(self, problem: PrioritizedProblem, rows: Rows | None = None) -> PrioritizedSolution:
        """Solve with the task rows ``rows`` (all rows when None)."""
        started = time.perf_counter()
        begun = self._start(problem)
        if isinstance(begun, PrioritizedSolution):
            return begun
        sub, ineq = begun
        sel = slice(None) if rows is None else rows
        A, r, w = problem.A[sel], problem.r[sel], problem.w[sel]
        t = time.perf_counter()
        H_y, g_y, _M = reduced_cost(problem.base, sub, A, r, w)
        x, report = self.engine.solve(0, "weighted", sub, H_y, g_y, ineq)
        report.seconds = time.perf_counter() - t
        if x is None:
            return self._failure(problem, report.status, report.message, [report], started)
        return self._finish(problem, x, [report], [sel], started)
