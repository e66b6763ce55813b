"""Inequality screening: solve with the rows that matter, verify the rest.

Whole-body QPs carry many inequality rows (friction pyramids, joint-limit bounds mapped
through the dynamics) of which only a handful are active at the solution. A dense backend
still pays for every row (DAQP and quadprog factor each one against ``H``). This wrapper
solves the QP with a *working subset* of the rows ``l <= C x <= u``:

1. the subset is the rows active or nearly active at the previous solution (their slack
   is below ``margin`` in the row's units), plus the rows of the last verification;
2. after the backend solves the smaller QP, every row is checked at ``x``; if an omitted row
   is violated (beyond ``tol``) it joins the subset and the QP is solved again.

The result is exact: the minimiser of a convex QP over a subset of its constraints, if it
satisfies the other constraints, is the minimiser of the whole QP. Equalities and bounds are
always passed as they are. After ``max_rounds`` rounds the full problem is solved (and its
nearly active rows seed the next subset).

Per cycle the subset is a few index operations on preallocated buffers: the sub-problem
object is reused while the subset's size and the source problem's arrays stay the same, so a
backend keeps its workspace and warm start across cycles.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..problem import QPProblem
from ..solution import QPSolution, SolveStatus
from .base import QPSolver

__all__ = ["WorkingSetSolver"]

_NO_ROWS = np.zeros(0, dtype=np.intp)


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
        self._rows: np.ndarray | None = None  # sorted indices of the kept rows of C
        self._m = -1  # number of rows of C the indices refer to
        self._sub: QPProblem | None = None
        self._source: tuple[Any, ...] = ()
        self._cx = np.zeros(0)
        self._slack = np.zeros(0)
        self.rounds = 0  # solves made by the last call
        self.rows_used = 0  # rows of C in the last successful solve

    def reset(self) -> None:
        """Forget the working subset and the backend's warm start."""
        self._rows = None
        self._sub = None
        self._source = ()
        self.inner.reset()

    def __getattr__(self, name: str) -> Any:  # options of the backend (eps_abs, ...)
        return getattr(self.inner, name)

    def _subproblem(self, p: QPProblem, rows: np.ndarray) -> QPProblem:
        """``p`` restricted to the rows ``rows`` of ``C``, in a reused problem object."""
        k = rows.shape[0]
        sub = self._sub
        source = self._source
        if (
            sub is None or sub.C.shape[0] != k or not source or source[0] is not p.H
            or source[1] is not p.g or source[2] is not p.A or source[3] is not p.b
            or source[4] is not p.lb or source[5] is not p.ub
        ):
            n = p.n
            sub = QPProblem(H=p.H, g=p.g, A=p.A, b=p.b, C=np.zeros((k, n)), l=np.zeros(k),
                            u=np.zeros(k), lb=p.lb, ub=p.ub)
            self._sub = sub
            self._source = (p.H, p.g, p.A, p.b, p.lb, p.ub)
        if k:  # mode="clip" writes straight into out (the indices are valid)
            p.C.take(rows, axis=0, out=sub.C, mode="clip")
            p.l.take(rows, out=sub.l, mode="clip")
            p.u.take(rows, out=sub.u, mode="clip")
        return sub

    def _slack_of(self, p: QPProblem, x: np.ndarray) -> np.ndarray:
        """Per row of ``C``, the distance to the nearer side (negative when violated)."""
        m = p.C.shape[0]
        if self._cx.shape[0] != m:
            self._cx = np.zeros(m)
            self._slack = np.zeros(m)
        cx, slack = self._cx, self._slack
        p.C.dot(x, out=cx)
        np.subtract(cx, p.l, out=slack)
        np.subtract(p.u, cx, out=cx)
        np.minimum(slack, cx, out=slack)
        return slack

    def solve(self, problem: QPProblem) -> QPSolution:
        """Solve ``problem`` exactly, with as few of its inequality rows as it needs."""
        p = problem
        m = p.n_in
        if m == 0:
            self.rounds = 1
            self.rows_used = 0
            return self._checked(p, self.inner.solve(p), 0.0)
        rows = self._rows
        if rows is None or self._m != m:
            rows = _NO_ROWS
        self._m = m
        inner = self.inner
        tol = -self.tol
        elapsed = 0.0
        iterations = 0
        for rounds in range(1, self.max_rounds + 1):
            sol = inner.solve(p if rows.shape[0] == m else self._subproblem(p, rows))
            elapsed += sol.solve_time
            iterations += max(sol.iterations, 0)
            if not sol.ok:
                break
            slack = self._slack_of(p, sol.x)
            worst = slack.item(slack.argmin())  # argmin: faster than min, NaN first too
            if not worst >= tol:  # some row violated (or NaN data: _checked says so)
                new = (slack < tol).nonzero()[0]
                if new.shape[0]:
                    new = new[~np.isin(new, rows, assume_unique=True)]
                if new.shape[0]:
                    rows = np.union1d(rows, new)
                    continue
            self._rows = (slack < self.margin).nonzero()[0]
            self.rounds = rounds
            self.rows_used = rows.shape[0]
            sol.solve_time = elapsed
            sol.iterations = iterations
            return self._checked(p, sol, worst)
        # the subset did not settle (or a sub-solve failed): solve the whole problem
        sol = inner.solve(p)
        self.rounds = self.max_rounds + 1
        self.rows_used = m
        sol.solve_time += elapsed
        if not sol.ok:
            self._rows = None
            return sol
        slack = self._slack_of(p, sol.x)
        self._rows = (slack < self.margin).nonzero()[0]  # seeds the next cycle's subset
        return self._checked(p, sol, slack.item(slack.argmin()))

    def _checked(self, p: QPProblem, sol: QPSolution, worst_slack: float) -> QPSolution:
        """Residual over the whole problem (``worst_slack``: the smallest slack of ``C``'s
        rows); NaN data (a skipped NaN row) fails the solve."""
        if sol.ok:
            residual = p.residual_without_inequalities(sol.x)
            if worst_slack != worst_slack:
                residual = worst_slack
            elif -worst_slack > residual:
                residual = -worst_slack
            if residual != residual:
                sol.status = SolveStatus.FAILED
                sol.message = f"{self.name}: NaN in the problem data"
                sol.x = np.full(p.n, np.nan)
            sol.primal_residual = residual
        return sol
