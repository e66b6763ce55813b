"""Exploit the previous cycle: predict the active set, screen the inequality rows.

Whole-body QPs carry many inequality rows (friction pyramids, joint-limit bounds mapped
through the dynamics) of which only a handful are active at the solution, and from one
control cycle to the next the active set rarely changes. This wrapper solves a QP in up to
three stages, each exact:

0. **Predicted active set** (``predict=True``). The rows and bounds active at the previous
   solution (slack below ``active_tol``) are held as equalities and the equality-constrained
   QP is solved directly, without the backend (one Cholesky of ``H``, see
   :func:`~ocra_optim.solvers.kkt.solve_on_active_set`). The answer is accepted only if it
   satisfies the KKT conditions of the whole problem: every other row and bound holds (to
   ``tol``), the equalities hold (to ``tol``), and the multiplier of every predicted row
   has the sign of an active inequality (up to ``dual_tol``); stationarity holds by
   construction. For a convex QP these conditions characterise the minimiser, so an
   accepted prediction *is* the solution.
1. **Working subset.** Otherwise the backend solves the QP with a subset of the rows
   ``l <= C x <= u``: the rows nearly active at the previous solution (slack below
   ``margin``, in the row's units) plus the rows of the last verification. Every row is then
   checked at ``x``; a violated one (beyond ``tol``) joins the subset and the QP is solved
   again. The minimiser of a convex QP over a subset of its constraints that satisfies the
   others is the minimiser of the whole QP.
2. **Whole problem.** After ``max_rounds`` rounds the backend solves the whole problem.

Equalities and bounds always go to the backend as they are. The checks of stages 0 and 1
are one compiled pass over the data (:func:`~ocra_optim.solvers.kkt.check_solution`); the
sub-problem object of stage 1 is reused while the subset's size and the source problem's
arrays stay the same, so a backend keeps its workspace and warm start across cycles.

After each solve :attr:`WorkingSetSolver.stage` says which stage answered and
:attr:`WorkingSetSolver.stages` counts them (``"predicted"``, ``"subset"``, ``"whole"``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy.optimize import nnls

from ..problem import QPProblem
from ..solution import QPSolution, SolveStatus
from .base import QPSolver
from .kkt import OK, check_solution, solve_on_active_set

__all__ = ["WorkingSetSolver"]

_NO_ROWS = np.zeros(0, dtype=np.intp)
_NONE = np.zeros(0)  # "no such bounds" for the kernels


class _Activity:
    """Output buffers of one check: slacks, active rows and bounds with their sides."""

    __slots__ = ("bound_side", "bounds", "n_act", "n_bact", "n_near", "near", "row_side",
                 "rows", "slack")

    def __init__(self, n: int, m: int) -> None:
        self.slack = np.zeros(m)
        self.rows = np.zeros(m, dtype=np.intp)
        self.row_side = np.zeros(m)
        self.bounds = np.zeros(n, dtype=np.intp)
        self.bound_side = np.zeros(n)
        self.near = np.zeros(m, dtype=np.intp)
        self.n_act = self.n_bact = self.n_near = 0

    def outputs(self) -> tuple[np.ndarray, ...]:
        return (self.slack, self.rows, self.row_side, self.bounds, self.bound_side, self.near)


class WorkingSetSolver:
    """Wrap a :class:`QPSolver`: predict the active set, show the backend only the rows
    that matter (see the module documentation).

    Args:
        inner: the backend adapter.
        tol: violation accepted on a row, bound or equality that a solve did not enforce.
        margin: rows whose slack at the last solution is below ``margin`` (absolute, in the
            row's units) stay in the working subset.
        max_rounds: verification rounds before falling back to the whole problem.
        predict: try the predicted active set first (stage 0).
        active_tol: a row or bound whose slack is below this is active (predicted for the
            next solve).
        dual_tol: a predicted multiplier may have the wrong sign by this much.
    """

    def __init__(
        self, inner: QPSolver, *, tol: float = 1e-9, margin: float = 1e-3, max_rounds: int = 3,
        predict: bool = True, active_tol: float = 1e-8, dual_tol: float = 1e-9,
    ) -> None:
        self.inner = inner
        inner.compute_residual = False  # computed here, once, over the whole problem
        self.name = inner.name
        self.tol = float(tol)
        self.margin = float(margin)
        self.max_rounds = int(max_rounds)
        self.predict = bool(predict)
        self.active_tol = float(active_tol)
        self.dual_tol = float(dual_tol)
        self._sub: QPProblem | None = None
        self._source: tuple[Any, ...] = ()
        # two activity buffers: the last solution's (the prediction) and the next one's
        self._size = (-1, -1)
        self._last: _Activity | None = None
        self._next: _Activity | None = None
        self._L = np.zeros((0, 0))
        self._known = False  # the last activity belongs to a solution of this structure
        # the active set held by the next prediction: rows of C and bounds, with their sides
        self._held: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._key: tuple[int, int, int, bool] = (-1, -1, -1, False)
        self.rounds = 0  # backend solves made by the last call
        self.rows_used = 0  # rows of C in the last successful solve
        self.stage = ""
        self.stages = {"predicted": 0, "subset": 0, "whole": 0}

    def reset(self) -> None:
        """Forget the working subset, the predicted active set and the backend's warm start."""
        self._sub = None
        self._source = ()
        self._known = False
        self._held = None
        self.inner.reset()

    def __getattr__(self, name: str) -> Any:  # options of the backend (eps_abs, ...)
        return getattr(self.inner, name)

    # ------------------------------------------------------------------ the solve
    def solve(self, problem: QPProblem) -> QPSolution:
        """Solve ``problem`` exactly, with as little work as the last solution allows."""
        p = problem
        n, m = p.n, p.n_in
        if self._size != (n, m):
            self._size = (n, m)
            self._last, self._next = _Activity(n, m), _Activity(n, m)
            self._L = np.zeros((n, n))
            self._known = False
            self._held = None
        key = (n, p.n_eq, m, p.lb is not None or p.ub is not None)
        if self._key != key:
            self._key = key
            self._known = False
            self._held = None
        if self.predict and self._held is not None:
            sol = self._predicted(p)
            if sol is not None:
                return sol
        return self._screened(p)

    def _check(self, p: QPProblem, x: np.ndarray) -> tuple[float, float, float]:
        """Check ``x`` into the next activity buffer; ``(row slack, bound slack, residual)``."""
        act = self._next
        assert act is not None
        lb = p.lb if p.lb is not None else _NONE
        ub = p.ub if p.ub is not None else _NONE
        worst, worst_b, residual, act.n_act, act.n_bact, act.n_near = check_solution(
            p.C, p.l, p.u, lb, ub, p.A, p.b, x, self.active_tol, self.margin, *act.outputs()
        )
        return worst, worst_b, residual

    def _adopt(self) -> None:
        """The checked activity becomes the prediction (and seeds the working subset)."""
        self._last, self._next = self._next, self._last
        self._known = True

    # ------------------------------------------------------------------ stage 0
    def _predicted(self, p: QPProblem) -> QPSolution | None:
        """The minimiser on the predicted active set, or None if it is not the optimum."""
        t0 = time.perf_counter()
        act, held = self._next, self._held
        assert act is not None and held is not None
        x = np.empty(p.n)
        code, residual, objective, act.n_act, act.n_bact, act.n_near = solve_on_active_set(
            p.H, p.g, p.A, p.b, p.C, p.l, p.u,
            p.lb if p.lb is not None else _NONE, p.ub if p.ub is not None else _NONE,
            *held, self.tol, self.dual_tol, self.active_tol, self.margin, self._L, x,
            *act.outputs(),
        )
        if code != OK:
            return None
        self.rows_used = held[0].shape[0]
        self._adopt()  # and the same rows stay held
        self.rounds = 0
        self.stage = "predicted"
        self.stages["predicted"] += 1
        return QPSolution(x, SolveStatus.SOLVED, 0, residual, time.perf_counter() - t0,
                          objective)

    # ------------------------------------------------------------------ stages 1 and 2
    def _screened(self, p: QPProblem) -> QPSolution:
        """The backend on a working subset of the rows, then on all of them."""
        m = p.n_in
        inner = self.inner
        if m == 0:
            self.rounds = 1
            self.rows_used = 0
            return self._finish(p, inner.solve(p), "subset")
        last = self._last
        assert last is not None
        # the rows nearly active at the last solution (sorted)
        rows = last.near[: last.n_near].copy() if self._known else _NO_ROWS
        elapsed = 0.0
        iterations = 0
        for rounds in range(1, self.max_rounds + 1):
            sol = inner.solve(p if rows.shape[0] == m else self._subproblem(p, rows))
            elapsed += sol.solve_time
            iterations += max(sol.iterations, 0)
            if not sol.ok:
                break
            check = self._check(p, sol.x)
            worst = check[0]
            if not worst >= -self.tol:  # some row violated (or NaN data: _finish says so)
                assert self._next is not None
                slack = self._next.slack
                new = (slack < -self.tol).nonzero()[0]
                if new.shape[0]:
                    new = new[~np.isin(new, rows, assume_unique=True)]
                if new.shape[0]:
                    rows = np.union1d(rows, new)
                    continue
            self.rounds = rounds
            self.rows_used = rows.shape[0]
            sol.solve_time = elapsed
            sol.iterations = iterations
            return self._finish(p, sol, "subset", check)
        # the subset did not settle (or a sub-solve failed): solve the whole problem
        sol = inner.solve(p)
        self.rounds = self.max_rounds + 1
        self.rows_used = m
        sol.solve_time += elapsed
        return self._finish(p, sol, "whole")

    def _finish(self, p: QPProblem, sol: QPSolution, stage: str,
                check: tuple[float, float, float] | None = None) -> QPSolution:
        """Residual over the whole problem (``check``: that of :meth:`_check` at ``sol.x``
        if already made); NaN data (a skipped NaN row) fails the solve. A good solution's
        active set becomes the next prediction."""
        self.stage = stage
        self.stages[stage] += 1
        if not sol.ok:
            self._known = False
            self._held = None
            return sol
        worst, worst_b, residual = check if check is not None else self._check(p, sol.x)
        residual = max(residual, -worst, -worst_b, 0.0)
        if residual != residual or worst != worst or worst_b != worst_b:
            sol.status = SolveStatus.FAILED
            sol.message = f"{self.name}: NaN in the problem data"
            sol.x = np.full(p.n, np.nan)
            self._known = False
            self._held = None
            return sol
        sol.primal_residual = residual
        self._adopt()
        if self.predict:
            self._held = self._independent_active_set(p, sol.x)
        return sol

    def _independent_active_set(
        self, p: QPProblem, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The active rows and bounds at a backend's solution ``x`` that carry its
        multipliers: the set the next prediction holds.

        Rows with zero slack can be linearly dependent (a contact point without force has
        all its friction rows active: four or five rows on three unknowns), and holding
        them all would make the prediction's ``G H^-1 G^T`` singular. The multipliers
        solve ``H x + g + A^T mu + sum_i s_i lambda_i c_i = 0`` with ``lambda >= 0`` over the
        candidates (``s_i`` their sides); a nonnegative least-squares solution (Lawson and
        Hanson) has a linearly independent support, which is the set returned.
        """
        act = self._last
        assert act is not None
        rows, row_side = act.rows[: act.n_act], act.row_side[: act.n_act]
        bounds, bound_side = act.bounds[: act.n_bact], act.bound_side[: act.n_bact]
        k_r, k_b = rows.shape[0], bounds.shape[0]
        if k_r + k_b == 0:
            return (_NO_ROWS, _NONE, _NO_ROWS, _NONE)
        n, n_eq = p.n, p.n_eq
        # columns: +-A^T (free multipliers), then each candidate toward its side (both
        # directions for a row whose two sides are equal)
        two_r, two_b = row_side == 0.0, bound_side == 0.0
        cols = [p.A.T, -p.A.T, p.C[rows].T * np.where(two_r, 1.0, row_side),
                -p.C[rows[two_r]].T]
        E = np.zeros((n, k_b))
        E[bounds, np.arange(k_b)] = np.where(two_b, 1.0, bound_side)
        cols += [E, -E[:, two_b]]
        M = np.concatenate(cols, axis=1)
        residual = p.H.dot(x)
        residual += p.g
        try:
            z, _ = nnls(M, -residual, maxiter=10 * M.shape[1])
        except Exception:  # no NNLS solution: hold every candidate, the check decides
            return (rows.copy(), row_side.copy(), bounds.copy(), bound_side.copy())
        j = 2 * n_eq
        on_r = z[j : j + k_r] > 0.0
        j += k_r
        on_r[two_r] |= z[j : j + int(two_r.sum())] > 0.0
        j += int(two_r.sum())
        on_b = z[j : j + k_b] > 0.0
        j += k_b
        on_b[two_b] |= z[j:] > 0.0
        return (rows[on_r], row_side[on_r], bounds[on_b], bound_side[on_b])

    # ------------------------------------------------------------------ helpers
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
