"""Inequality screening: solve with the rows that matter, verify the rest.

Whole-body QPs carry many inequality rows (friction pyramids, joint-limit bounds mapped
through the dynamics) of which only a handful are active at the solution. A dense backend
still pays for every row (DAQP and quadprog factor each one against ``H``). This wrapper
solves the QP with a *working subset* of the rows ``l <= C x <= u``:

1. the subset is the rows active or nearly active at the previous solution (their slack
   is below ``margin`` times the row's scale), plus the rows of the last verification;
2. after the backend solves the smaller QP, every omitted row is checked at ``x``; if any is
   violated (beyond ``tol``) it joins the subset and the QP is solved again.

The result is exact: the minimiser of a convex QP over a subset of its constraints, if it
satisfies the other constraints, is the minimiser of the whole QP. Equalities and bounds are
always passed as they are. After ``max_rounds`` rounds the full problem is solved.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..problem import QPProblem
from ..solution import QPSolution, SolveStatus
from .base import QPSolver

__all__ = ["WorkingSetSolver"]


class WorkingSetSolver:
    """Wrap a :class:`QPSolver` so that it only sees the inequality rows that matter.

    Args:
        inner: the backend adapter.
        tol: violation accepted on an omitted row at the solution.
        margin: rows whose slack at the last solution is below ``margin`` (absolute, in the
            row's units) stay in the working subset.
        max_rounds: verification rounds before falling back to the full problem.
    """

    def __init__(
        self, inner: QPSolver, *, tol: float = 1e-9, margin: float = 1e-3, max_rounds: int = 3
    ) -> None:
        self.inner = inner
        inner.compute_residual = False  # computed here, once, over the whole problem
        self.name = inner.name
        self.tol = float(tol)
        self.margin = float(margin)
        self.max_rounds = int(max_rounds)
        self._keep: np.ndarray | None = None  # boolean mask over rows of C
        self._sub: QPProblem | None = None
        self.rounds = 0  # solves made by the last call
        self.rows_used = 0  # rows of C in the last successful solve

    def reset(self) -> None:
        """Forget the working subset and the backend's warm start."""
        self._keep = None
        self._sub = None
        self.inner.reset()

    def __getattr__(self, name: str) -> Any:  # options of the backend (eps_abs, ...)
        return getattr(self.inner, name)

    def _subproblem(self, p: QPProblem, keep: np.ndarray) -> QPProblem:
        return QPProblem(
            H=p.H, g=p.g, A=p.A, b=p.b, C=p.C[keep], l=p.l[keep], u=p.u[keep], lb=p.lb, ub=p.ub
        )

    def solve(self, problem: QPProblem) -> QPSolution:
        """Solve ``problem`` exactly, with as few of its inequality rows as it needs."""
        p = problem
        m = p.n_in
        if m == 0:
            self.rounds = 1
            return self.inner.solve(p)
        keep = self._keep
        if keep is None or keep.shape != (m,):
            keep = np.zeros(m, dtype=bool)
        elapsed = 0.0
        iterations = 0
        for rounds in range(1, self.max_rounds + 1):
            sol = self.inner.solve(self._subproblem(p, keep) if not keep.all() else p)
            elapsed += sol.solve_time
            iterations += max(sol.iterations, 0)
            if not sol.ok:
                break
            cx = p.C @ sol.x
            low = cx - p.l  # slack to the lower side (>= 0 when satisfied)
            high = p.u - cx
            violated = (low < -self.tol) | (high < -self.tol)
            if not violated.any():
                self._keep = (low < self.margin) | (high < self.margin)
                self.rounds = rounds
                self.rows_used = int(keep.sum())
                sol.solve_time = elapsed
                sol.iterations = iterations
                return self._checked(p, sol)
            keep = keep | violated
        # the subset did not settle (or a sub-solve failed): solve the whole problem
        sol = self.inner.solve(p)
        self.rounds = self.max_rounds + 1
        self.rows_used = m
        sol.solve_time += elapsed
        self._keep = None
        return self._checked(p, sol)

    def _checked(self, p: QPProblem, sol: QPSolution) -> QPSolution:
        """Residual over the whole problem; NaN data (a skipped NaN row) fails the solve."""
        if sol.ok:
            residual = p.primal_residual(sol.x)
            if residual != residual:
                sol.status = SolveStatus.FAILED
                sol.message = f"{self.name}: NaN in the problem data"
                sol.x = np.full(p.n, np.nan)
            sol.primal_residual = residual
        return sol
