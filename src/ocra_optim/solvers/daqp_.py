"""DAQP: a dual active-set method, through its own ``daqp.Model`` API (not qpsolvers).

Backend form (``daqp.Model.setup(H, f, A, bupper, blower, sense)``)::

    min 1/2 x^T H x + f^T x   s.t.   blower <= [x_1..x_k; A x] <= bupper

where the first ``k = len(bupper) - rows(A)`` entries are simple bounds on ``x_1..x_k``, and
``sense[i] = 5`` marks row ``i`` as an equality. Our problem maps onto it with ``f = g``,
``A_daqp = [A; C]``, ``bupper = [ub; b; u]`` and ``blower = [lb; b; l]`` (``sense = 5`` on
the ``b`` rows). The bound block (``k = n``) is there only when ``lb`` or ``ub`` is given; a
missing side is ``-inf``/``+inf``, which DAQP treats as no constraint.

Warm start: the ``daqp.Model`` workspace is set up once and then updated in place while the
dimensions do not change (``warm_start=True``); DAQP starts each solve from the previous
active set, which usually takes a handful of iterations on a control loop. ``H`` and
``[A; C]`` are handed to ``update`` only when they changed since the previous call (the
factorization behind them is the expensive part of an update); ``g`` and the bounds always.
With ``warm_start=False`` each solve starts from the empty active set (equalities only).

Options: ``eps_abs`` is DAQP's ``primal_tol`` (default here 1e-9, DAQP's own is 1e-6; an
inactive constraint may be violated by that much), ``max_iter`` its ``iter_limit`` (default
DAQP's). ``eps_rel`` has no counterpart. Any key of ``daqp.Model().settings`` (``dual_tol``,
``eps_prox``, ``time_limit``...) is a backend setting. With the default ``eps_prox < 0`` DAQP
regularises a semidefinite ``H`` itself.

Statuses: exit flags 1 (optimal) and 2 (soft optimal) give :attr:`SolveStatus.SOLVED`;
-1 (infeasible) :attr:`~SolveStatus.INFEASIBLE`; -4 (iteration limit) and -7 (time limit)
:attr:`~SolveStatus.MAX_ITER`; -2 (cycling), -3 (unbounded), -5 (non-convex), -6
(overdetermined initial active set), -8 (unsupported) and setup failures
:attr:`~SolveStatus.FAILED`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import daqp
import numpy as np

from ..problem import QPProblem
from ..solution import SolveStatus
from .base import Outcome, QPSolver, same_data

__all__ = ["DaqpSolver"]

_EQUALITY = 5  # DAQP sense flag of an equality row

_EXIT_NAMES = {
    2: "soft optimal",
    1: "optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "non-convex",
    -6: "overdetermined initial active set",
    -7: "time limit",
    -8: "unsupported",
}


def _exit_status(flag: int) -> SolveStatus:
    if flag > 0:
        return SolveStatus.SOLVED
    if flag == -1:
        return SolveStatus.INFEASIBLE
    if flag in (-4, -7):
        return SolveStatus.MAX_ITER
    return SolveStatus.FAILED


class DaqpSolver(QPSolver):
    """DAQP behind the :class:`QPSolver` interface (see the module documentation)."""

    name: str = "daqp"
    default_eps_abs: ClassVar[float | None] = 1e-9

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self._check_settings(daqp.Model().settings)
        self._backend_settings = dict(self.settings)
        if self.eps_abs is not None:
            self._backend_settings["primal_tol"] = self.eps_abs
        if self.max_iter is not None:
            self._backend_settings["iter_limit"] = self.max_iter
        self._model: Any = None
        self._key: tuple[int, int, int, bool] | None = None
        self._setup_needed = True
        self._updates: dict[str, np.ndarray] = {}

    def reset(self) -> None:
        self._model = None
        self._key = None

    def _is_warm(self, problem: QPProblem) -> bool:
        return self.warm_start and self._model is not None and self._key == self._key_of(problem)

    @staticmethod
    def _key_of(p: QPProblem) -> tuple[int, int, int, bool]:
        return (p.n, p.n_eq, p.n_in, p.lb is not None or p.ub is not None)

    def _allocate(self, key: tuple[int, int, int, bool]) -> None:
        n, n_eq, n_in, bounded = key
        nb = n if bounded else 0
        m = nb + n_eq + n_in
        self._H = np.zeros((n, n))
        self._f = np.zeros(n)
        self._A = np.zeros((n_eq + n_in, n))
        self._bu = np.full(m, np.inf)
        self._bl = np.full(m, -np.inf)
        self._sense = np.zeros(m, dtype=np.int32)
        self._sense[nb:nb + n_eq] = _EQUALITY
        self._nb = nb

    def _prepare(self, problem: QPProblem) -> None:
        p = problem
        key = self._key_of(p)
        n_eq = p.n_eq
        if key != self._key or self._model is None:
            self._allocate(key)
            self._model = daqp.Model()
            if self._backend_settings:
                self._model.settings = self._backend_settings
            self._key = key
            self._setup_needed = True
        nb = self._nb
        updates: dict[str, np.ndarray] = {}
        if self._setup_needed or not same_data(self._H, p.H):
            np.copyto(self._H, p.H)
            updates["H"] = self._H
        A_eq, A_in = self._A[:n_eq], self._A[n_eq:]
        if self._setup_needed or not (same_data(A_eq, p.A) and same_data(A_in, p.C)):
            np.copyto(A_eq, p.A)
            np.copyto(A_in, p.C)
            updates["A"] = self._A
        np.copyto(self._f, p.g)
        bu, bl = self._bu, self._bl
        if nb:
            if p.ub is not None:
                np.copyto(bu[:nb], p.ub)
            else:
                bu[:nb] = np.inf
            if p.lb is not None:
                np.copyto(bl[:nb], p.lb)
            else:
                bl[:nb] = -np.inf
        np.copyto(bu[nb:nb + n_eq], p.b)
        np.copyto(bl[nb:nb + n_eq], p.b)
        np.copyto(bu[nb + n_eq:], p.u)
        np.copyto(bl[nb + n_eq:], p.l)
        updates["f"] = self._f
        updates["bupper"] = bu
        updates["blower"] = bl
        if not self.warm_start:
            updates["sense"] = self._sense  # DAQP copies it; ours stays all-inactive
        self._updates = updates

    def _call(self) -> Any:
        model = self._model
        if self._setup_needed:
            flag, _ = model.setup(self._H, self._f, self._A, self._bu, self._bl, self._sense)
            if flag < 0:
                return None, flag, "setup"
            self._setup_needed = False
        else:
            flag = model.update(**self._updates)
            if flag < 0:
                return None, flag, "update"
        return model.solve(), 0, ""

    def _unpack(self, raw: Any) -> Outcome:
        result, flag, stage = raw
        if result is None:
            name = _EXIT_NAMES.get(flag, "unknown")
            return None, _exit_status(flag), -1, f"daqp: {stage} failed, exit flag {flag} ({name})"
        x, _fval, flag, info = result
        status = _exit_status(int(flag))
        iterations = int(info.get("iterations", -1))
        if status is SolveStatus.SOLVED:
            return x, status, iterations, ""
        name = _EXIT_NAMES.get(int(flag), "unknown")
        return None, status, iterations, f"daqp: exit flag {int(flag)} ({name})"
