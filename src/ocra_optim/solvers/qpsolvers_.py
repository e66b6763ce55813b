"""Any backend of qpsolvers (``qpsolvers.available_solvers``), through ``qpsolvers.solve_problem``.

Backend form (``qpsolvers.Problem(P, q, G, h, A, b, lb, ub)``)::

    min 1/2 x^T P x + q^T x   s.t.   G x <= h,   A x = b,   lb <= x <= ub

Our problem maps onto it with ``P = H``, ``q = g``, the equalities and bounds unchanged
(qpsolvers accepts infinite bounds), and ``l <= C x <= u`` turned into one-sided rows
``G = [C_u; -C_l]``, ``h = [u; -l]`` with a row only for each finite side. ``G`` and ``h``
live in buffers refilled in place; they are rebuilt only when the dimensions or the pattern
of infinite entries change. qpsolvers itself converts the problem to each backend's form on
every call, so this path is slower than the dedicated adapters (quadprog, ProxQP, DAQP):
use it for the backends that have no adapter of their own, or to compare.

Warm start: with ``warm_start=True`` the previous solution is passed as ``initvals`` when
the dimensions did not change and the backend uses warm starts (qpsolvers ignores
``initvals`` for quadprog, Clarabel, ECOS, PIQP, qpOASES... as of qpsolvers 4). A
warm-started solve that fails or ends infeasible is retried once without ``initvals``.

Options: ``eps_abs``, ``eps_rel`` and ``max_iter`` are translated into the backend's own
keyword for the backends listed in :data:`OPTION_NAMES` (a backend without an entry ignores
them and keeps qpsolvers' defaults). For ProxQP the defaults here are tight (``eps_abs``
1e-9, ``eps_rel`` 1e-12, ``max_iter`` 1000) as in the dedicated adapter; other backends keep
their own defaults unless given, which for first-order methods (OSQP, SCS) are loose.
(qpsolvers' one-shot ProxQP call cannot set ``eps_primal_inf``, so on small-scale data this
path may report a feasible problem infeasible where the dedicated adapter does not.)
Any other keyword is passed to ``solve_problem`` verbatim (a backend setting).

Statuses: qpsolvers only says whether a solution was found. When it was not, the status is
:attr:`SolveStatus.INFEASIBLE` or :attr:`~SolveStatus.MAX_ITER` when the backend's own status
(if qpsolvers passes it on in ``extras["info"]``) says so, :attr:`~SolveStatus.FAILED`
otherwise; the warnings qpsolvers emitted go into the message. An exception is
:attr:`~SolveStatus.FAILED`.
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

import numpy as np
import qpsolvers

from ocra_utils import UnknownSolverError

from ..problem import QPProblem
from ..solution import SolveStatus
from ._rows import OneSidedRows
from .base import Duals, Outcome, QPSolver

__all__ = ["OPTION_NAMES", "QpsolversSolver"]

#: Backend keyword for each common option, per qpsolvers backend.
OPTION_NAMES: dict[str, dict[str, str]] = {
    "clarabel": {"eps_abs": "tol_feas", "max_iter": "max_iter"},
    "cvxopt": {"eps_abs": "feastol", "max_iter": "maxiters"},
    "daqp": {"eps_abs": "primal_tol", "max_iter": "iter_limit"},
    "ecos": {"eps_abs": "feastol", "max_iter": "max_iters"},
    "highs": {"eps_abs": "primal_feasibility_tolerance"},
    "hpipm": {"max_iter": "iter_max"},
    "osqp": {"eps_abs": "eps_abs", "eps_rel": "eps_rel", "max_iter": "max_iter"},
    "piqp": {"eps_abs": "eps_abs", "eps_rel": "eps_rel"},
    "proxqp": {"eps_abs": "eps_abs", "eps_rel": "eps_rel", "max_iter": "max_iter"},
    "qpalm": {"eps_abs": "eps_abs", "eps_rel": "eps_rel", "max_iter": "max_iter"},
    "scs": {"eps_abs": "eps_abs", "eps_rel": "eps_rel", "max_iter": "max_iters"},
}

#: Defaults of the common options per backend, where ours differ from qpsolvers'.
OPTION_DEFAULTS: dict[str, dict[str, float]] = {
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 1e-12, "max_iter": 1000},
    "daqp": {"eps_abs": 1e-9},
}

#: Backends whose qpsolvers wrapper ignores ``initvals``.
NO_WARM_START = frozenset({
    "clarabel", "copt", "ecos", "gurobi", "jaxopt_osqp", "mosek", "piqp", "qpax", "qpoases",
    "qpswift", "qtqp", "quadprog",
})


class QpsolversSolver(QPSolver):
    """One qpsolvers backend behind the :class:`QPSolver` interface.

    Args:
        backend: a name in ``qpsolvers.available_solvers``.
        **options: the common options and backend settings (see the module documentation).

    Its :attr:`name` is ``"qpsolvers:<backend>"``.
    """

    name: str = "qpsolvers"  # replaced per instance
    _retry_statuses: ClassVar[frozenset[SolveStatus]] = frozenset(
        {SolveStatus.FAILED, SolveStatus.INFEASIBLE}
    )

    def __init__(self, backend: str, **options: Any) -> None:
        if backend not in qpsolvers.available_solvers:
            raise UnknownSolverError(
                backend, qpsolvers.available_solvers, context="in qpsolvers.available_solvers"
            )
        defaults = OPTION_DEFAULTS.get(backend, {})
        for key, value in defaults.items():
            if options.get(key) is None:
                options[key] = value
        self.backend = backend
        self.independent_duals = backend in ("quadprog", "daqp")  # active-set methods
        self.name = f"qpsolvers:{backend}"
        super().__init__(**options)
        self._kwargs: dict[str, Any] = dict(self.settings)
        for option, keyword in OPTION_NAMES.get(backend, {}).items():
            value = getattr(self, option)
            if value is not None:
                self._kwargs[keyword] = value
        self._uses_initvals = self.warm_start and backend not in NO_WARM_START
        self._rows = OneSidedRows("<=", with_equalities=False, with_bounds=False)
        self._x_prev: np.ndarray | None = None
        self._qp: Any = None

    def reset(self) -> None:
        self._rows.reset()
        self._x_prev = None

    def _is_warm(self, problem: QPProblem) -> bool:
        return (self._uses_initvals and self._x_prev is not None
                and self._x_prev.shape[0] == problem.n)

    def _prepare(self, problem: QPProblem) -> None:
        p = problem
        rows = self._rows
        rows.fill(p)
        has_rows = rows.m > 0
        self._qp = qpsolvers.Problem(
            _writable(p.H), _writable(p.g),
            rows.M if has_rows else None, rows.d if has_rows else None,
            _writable(p.A) if p.n_eq else None, _writable(p.b) if p.n_eq else None,
            _writable(p.lb), _writable(p.ub),
        )
        self._initvals = self._x_prev if self._is_warm(p) else None

    def _call(self) -> Any:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            solution = qpsolvers.solve_problem(
                self._qp, self.backend, initvals=self._initvals, verbose=self.verbose,
                **self._kwargs,
            )
        return solution, caught

    def _duals(self, problem: QPProblem) -> Duals:
        """qpsolvers' ``y``, ``z`` (over our one-sided rows, mapped back) and ``z_box``."""
        sol = getattr(self, "_solution", None)
        if sol is None:
            return None, None, None
        y, z_rows, z_box = _as_array(sol.y), _as_array(sol.z), _as_array(sol.z_box)
        if y is not None and y.shape[0] != problem.n_eq:
            y = None
        if (problem.lb is None and problem.ub is None) or (z_box is not None
                                                         and z_box.shape[0] != problem.n):
            z_box = None
        rows = self._rows
        if rows.m == 0:
            z = np.zeros(problem.n_in)
        elif z_rows is None or z_rows.shape[0] != rows.m:
            return y, None, z_box
        else:
            _, z, _ = rows.duals(z_rows, problem, y)
        return y, z, z_box

    def _unpack(self, raw: Any) -> Outcome:
        solution, caught = raw
        extras = solution.extras or {}
        iterations = _iterations(extras)
        notes = "; ".join(str(w.message) for w in caught)
        self._solution = solution
        if solution.found and solution.x is not None:
            x = np.array(solution.x, dtype=float)
            if self._uses_initvals:
                self._x_prev = x
            return x, SolveStatus.SOLVED, iterations, ""
        status, said = SolveStatus.FAILED, "no solution found"
        info = extras.get("info")
        backend_status = getattr(info, "status", None)
        if backend_status is not None:
            said = str(backend_status)
            text = said.lower()
            if "infeas" in text and "dual" not in text:
                status = SolveStatus.INFEASIBLE
            elif "iter" in text:
                status = SolveStatus.MAX_ITER
        message = f"{self.name}: {said}" + (f" ({notes})" if notes else "")
        return None, status, iterations, message


def _as_array(value: Any) -> np.ndarray | None:
    return None if value is None else np.array(value, dtype=float).reshape(-1)


def _writable(arr: np.ndarray | None) -> np.ndarray | None:
    """``arr``, or a copy of it if it is read-only (some backends' bindings want writable
    buffers even though they do not write to them)."""
    if arr is None or arr.flags.writeable:
        return arr
    return np.array(arr)


def _iterations(extras: dict[str, Any]) -> int:
    """Iteration count from qpsolvers' ``extras``, where a backend passes it on; else -1."""
    value = extras.get("iterations")
    if value is None:
        value = getattr(extras.get("info"), "iter", None)
    if value is None:
        return -1
    try:
        return int(np.ravel(value)[0])
    except (TypeError, ValueError, IndexError):
        return -1
