"""Strict prioritization (HOCRA's): a cascade of levels, each kept optimal by the ones below.

Levels ``k = 0, 1, ...`` (0 highest), each a weighted least-squares cost
``f_k(x) = 0.5 || A_k x - r_k ||^2_{W_k}``. Level ``k`` solves

.. math::

    x_k^* = \\arg\\min_x \\; f_k(x) + \\tfrac12 x^T H x + g^T x
    \\quad \\text{s.t.} \\quad \\text{hard constraints}, \\quad
    A_j x = A_j x_j^* \\;\\; (j < k)

**Why fix the task values** ``A_j x`` **and not a residual bound.** A level's cost depends on
``x`` only through ``t = W^{1/2} A_j x``, and is strictly convex in ``t``. Over the
(convex) feasible set, the optimal ``t`` is therefore unique, even when the level cannot be
met exactly (conflicting or rank-deficient rows, active inequalities): the set of ``x``
that are optimal for level ``j`` is exactly ``{feasible x : A_j x = A_j x_j^*}``. Holding
the task values keeps every higher level's residual *vector*, hence its residual norm,
unchanged, with or without active inequalities. (Holding ``A^T W (A x - r) = 0``
instead, the stationarity of an unconstrained level, would be wrong once an inequality is
active.) The regularisation ``0.5 x^T H x + g^T x`` is in every level; it decides between
the ``x`` a level leaves free and makes every stage strictly convex, and a lower level may
change those choices (forces, torques...) but never the task values above it.

**Nullspace elimination.** The held rows are equalities; the cascade never passes them to
the backend. The hard equalities give ``x = x0 + Z_0 y`` (pivoted QR, orthonormal
``Z_0``); after level ``k`` the rows ``A_k Z_k`` of positive weight are factored (pivoted
QR) and ``Z_{k+1} = Z_k N_k``, ``N_k`` an orthonormal basis of their kernel, through
``x_k^*``. Directions whose pivot is below ``rank_tol`` times the largest row norm stay
free (rank deficiency). Each later level is a smaller problem in ``y``, and a level that has
no freedom left is not solved at all. Every stage tries its unconstrained minimiser first
and calls the QP backend only when an inequality is violated (see :mod:`._engine`).

**Predicted cascade** (``predict=True``, the default). From one control cycle to the next
each level's active set rarely changes. Level ``k`` is then solved as one QP over ``x``:
its cost plus the regularisation, the hard constraints, and the held task values
``A_j x = A_j x_j^*`` as equality rows, on the active set its previous solution had
(:class:`~ocra_optim.solvers.prediction.ActiveSetPredictor`: one Cholesky factorisation,
the KKT conditions of the level's whole QP checked, so an accepted level is that level's
exact minimiser, the same as the nullspace cascade's). If any level's prediction is not its
optimum, the cycle runs the nullspace cascade above, whose level solutions then teach the
predictors. Held rows that are linearly dependent (a rank-deficient level) cannot be held
as equalities; the predicted cascade then pauses for a growing number of calls (up to 256)
instead of failing every cycle.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ._engine import reduced_cost
from ._predicted import held_rows
from .base import CascadeStrategy, budget_note
from .problem import PrioritizedProblem, PrioritizedSolution, Rows, StageReport

__all__ = ["HierarchicalStrategy"]


class HierarchicalStrategy(CascadeStrategy):
    """The strict cascade of the module documentation.

    Args:
        predict: solve each level on the active set its previous solution had, with the
            higher levels' task values held as equalities (see "Predicted cascade" in the
            module documentation); the nullspace cascade runs whenever a level's
            prediction is not its optimum.
        Other arguments: see :class:`~ocra_optim.prioritization.base.CascadeStrategy`.
    """

    def solve(
        self, problem: PrioritizedProblem, levels: Sequence[Rows],
        labels: Sequence[str] | None = None, *, deadline: float | None = None,
    ) -> PrioritizedSolution:
        """Solve the cascade of ``levels`` (row selections, highest priority first).

        ``labels`` name the levels in the stage reports (default ``"level k"``). The
        solution's ``residuals`` are the levels' weighted residual norms at ``x``.
        ``deadline``: no level but the first starts after it (see :mod:`.base`).
        """
        started = time.perf_counter()
        self.deadline = deadline
        levels = list(levels) if len(levels) else [slice(0, 0)]
        names = list(labels) if labels is not None else []
        if len(names) != len(levels):  # no labels, or none for the one empty level
            names = [f"level {k}" for k in range(len(levels))]
        if self.predict and self.predicted.count_down_pause():
            solved = self._solve_predicted(problem, levels, names, started)
            if solved is not None:
                self._answered(True)
                return solved
        self._answered(False)
        return self._solve_nullspace(problem, levels, names, started)

    # ------------------------------------------------------------------ predicted cascade
    def _solve_predicted(
        self, problem: PrioritizedProblem, levels: list[Rows], names: list[str],
        started: float,
    ) -> PrioritizedSolution | None:
        """Every level on its predicted active set, or None as soon as one is not optimal."""
        held: list[tuple[np.ndarray, np.ndarray]] = []
        stages: list[StageReport] = []
        last = len(levels) - 1
        x = None
        residual = 0.0
        for k, rows in enumerate(levels):
            if k and self._past_deadline():
                return self._stopped(problem, x, stages, levels, started, names[k], residual)
            t = time.perf_counter()
            qp = self.predicted.problem(k, problem, rows, None, held)
            found = self.predicted.solve(k, qp)
            if found is None:
                if k and self._past_deadline():  # no time left for the nullspace cascade
                    return self._stopped(problem, x, stages, levels, started, names[k],
                                         residual)
                return None
            x, residual = found
            if k < last:
                held.append(held_rows(problem, rows, x))
            stages.append(StageReport(label=names[k], seconds=time.perf_counter() - t,
                                      dim=problem.n - qp.n_eq))
        assert x is not None
        return self._finish(problem, x, stages, levels, started, primal_residual=residual)

    def _learn(self, problem: PrioritizedProblem, levels: list[Rows],
               solutions: list[np.ndarray]) -> None:
        """Each level's predictor learns the active set of its nullspace solution."""
        held: list[tuple[np.ndarray, np.ndarray]] = []
        for k, (rows, xk) in enumerate(zip(levels, solutions, strict=False)):
            self.predicted.learn(k, self.predicted.problem(k, problem, rows, None, held), xk)
            held.append(held_rows(problem, rows, xk))

    # ------------------------------------------------------------------ nullspace cascade
    def _solve_nullspace(
        self, problem: PrioritizedProblem, levels: list[Rows], names: list[str],
        started: float,
    ) -> PrioritizedSolution:
        begun = self._start(problem)
        if isinstance(begun, PrioritizedSolution):
            return begun
        sub, ineq = begun
        stages: list[StageReport] = []
        solutions: list[np.ndarray] = []
        x: np.ndarray | None = None
        note = ""
        last = len(levels) - 1
        for k, rows in enumerate(levels):
            if x is not None and self._past_deadline():
                note = f"{budget_note(names[k])}; the solution of the levels above it is used"
                break
            t = time.perf_counter()
            A, r, w = problem.A[rows], problem.r[rows], problem.w[rows]
            H_y, g_y, M = reduced_cost(problem.base, sub, A, r, w)
            xk, report = self.engine.solve(k, names[k], sub, H_y, g_y, ineq,
                                            relax=x is not None, deadline=self.deadline)
            if xk is None:
                report.seconds = time.perf_counter() - t
                stages.append(report)
                if x is None:
                    return self._failure(problem, report.status, report.message, stages, started)
                note = (f"{names[k]} failed ({report.message}); the solution of the levels "
                        "above it is used")
                break
            x = xk
            solutions.append(xk)
            if k < last:
                keep = w > 0
                if keep.all():
                    sub, _rank = sub.restricted(A, x, self.rank_tol, BZ=M)
                else:
                    sub, _rank = sub.restricted(A[keep], x, self.rank_tol, BZ=M[keep])
            report.seconds = time.perf_counter() - t
            stages.append(report)
        assert x is not None
        if self.predict and not note:
            self._learn(problem, levels, solutions)
        return self._finish(problem, x, stages, levels, started, note)
