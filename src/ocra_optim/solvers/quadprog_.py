"""quadprog: the Goldfarb-Idnani dual active-set method, dense.

Backend form (``quadprog.solve_qp(G, a, C, b, meq)``)::

    min 1/2 x^T G x - a^T x   s.t.   C^T x >= b,  the first meq columns of C as equalities

Our problem maps onto it with ``G = H``, ``a = -g`` and the columns of ``C`` being the rows
``[A; C_l; -C_u; I_lb; -I_ub]``: the ``n_eq`` equality rows first, then one row per *finite*
side of ``l <= C x <= u`` and of ``lb <= x <= ub`` (an infinite side has no row). The stacked
matrix and right-hand side live in buffers that are refilled in place; they are rebuilt only
when the dimensions or the pattern of infinite entries change.

``H`` must be **positive definite** (quadprog factorizes it with a Cholesky decomposition);
a semidefinite ``H`` gives :attr:`SolveStatus.FAILED` with quadprog's "matrix G is not
positive definite". The adapter does not regularise ``H`` behind your back: add a small
multiple of the identity yourself (the controllers do, through their regularisation task),
or use ProxQP or DAQP, which accept semidefinite Hessians.

Warm start: none. The dual method always starts from the unconstrained minimum, so
``warm_start``, ``eps_abs``, ``eps_rel`` and ``max_iter`` have no effect (the method is
exact up to rounding and finite). quadprog takes no settings.

Statuses: success gives :attr:`SolveStatus.SOLVED` (iterations = quadprog's iteration
count); "constraints are inconsistent" gives :attr:`SolveStatus.INFEASIBLE`; any other
error (not positive definite, ...) :attr:`SolveStatus.FAILED`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import quadprog

from ..problem import QPProblem
from ..solution import SolveStatus
from ._rows import OneSidedRows
from .base import Duals, Outcome, QPSolver

__all__ = ["QuadprogSolver"]


class QuadprogSolver(QPSolver):
    """quadprog behind the :class:`QPSolver` interface (see the module documentation)."""

    name: str = "quadprog"
    independent_duals = True  # Goldfarb-Idnani adds only independent constraints

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self._check_settings(())
        self._rows = OneSidedRows(">=", with_equalities=True, with_bounds=True)
        self._a = np.zeros(0)
        self._H: np.ndarray = np.zeros((0, 0))
        self._lagrangian = np.zeros(0)

    def reset(self) -> None:
        self._rows.reset()

    def _drop_warm_start(self) -> None:
        pass  # no warm start to drop; the row layout stays valid after a failure

    def _prepare(self, problem: QPProblem) -> None:
        self._rows.fill(problem)
        if self._a.shape[0] != problem.n:
            self._a = np.zeros(problem.n)
        np.negative(problem.g, out=self._a)
        H = problem.H
        # quadprog's Cython signature wants writable buffers (it does not write to G).
        self._H = H if H.flags.writeable else np.array(H)

    def _call(self) -> Any:
        rows = self._rows
        if rows.m == 0:
            return quadprog.solve_qp(self._H, self._a)
        # M is C-contiguous (m, n): its transpose is the Fortran-ordered (n, m) quadprog wants.
        return quadprog.solve_qp(self._H, self._a, rows.M.T, rows.d, rows.n_eq)

    def _unpack(self, raw: Any) -> Outcome:
        x, _f, _xu, iterations, lagrangian = raw[:5]
        self._lagrangian = lagrangian
        return x, SolveStatus.SOLVED, int(iterations[0]), ""

    def _duals(self, problem: QPProblem) -> Duals:
        """quadprog's ``lagrangian`` (one per stacked row, ``>= 0``), mapped back."""
        if self._rows.m == 0 or self._lagrangian.shape[0] != self._rows.m:
            return (np.zeros(problem.n_eq), np.zeros(problem.n_in),
                    None if problem.lb is None and problem.ub is None else np.zeros(problem.n))
        return self._rows.duals(self._lagrangian, problem)

    def _status_from_exception(self, exc: Exception) -> SolveStatus:
        if isinstance(exc, ValueError) and "inconsistent" in str(exc):
            return SolveStatus.INFEASIBLE
        return SolveStatus.FAILED
