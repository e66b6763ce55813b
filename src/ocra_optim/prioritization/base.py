"""The common base of the strategies: options, the stage engine, the result bookkeeping.

**Deadlines.** A cascade's ``solve(..., deadline=t)`` (``t`` a :func:`time.perf_counter`
time) starts no stage once ``t`` has passed, except the first (without it there is no
answer); the result is then the solution of the stages solved so far, ``degraded``, its
message "cycle budget spent before <label>; ...". Every stage hands ``t`` to the stage
engine (:meth:`~ocra_optim.prioritization._engine.StageEngine.solve`: its backend calls
get what is left, no working-set round after the first starts once it has passed). The
predicted cascade stops the same way; one whose prediction fails after the deadline
returns the predicted stages solved so far instead of starting the nullspace cascade.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocra_utils import InvalidValueError, as_scalar

from ..solution import SolveStatus
from ..solvers.base import deadline_passed
from ._engine import Inequalities, StageEngine, Subspace
from ._predicted import PredictedStages
from .problem import PrioritizedProblem, PrioritizedSolution, Rows, StageReport

__all__ = ["CascadeStrategy", "PrioritizationStrategy", "budget_note"]


def budget_note(label: str) -> str:
    """The note of a cascade stopped by its deadline before the stage ``label``."""
    return f"cycle budget spent before {label}"


def _positive(value: float, name: str) -> float:
    val = as_scalar(value, name)  # a typed error for None or a string, not float()'s
    if not val > 0.0:
        raise InvalidValueError(f"{name}: expected a finite number > 0, got {value!r}")
    return val


class PrioritizationStrategy:
    """Options shared by every strategy.

    Args:
        solver: QP backend for the stages whose unconstrained minimiser is infeasible (a
            name for :func:`~ocra_optim.get_solver`).
        solver_options: options for that backend.
        rank_tol: relative rank tolerance of the hard equalities and of the rows a stage
            holds (a direction whose pivot is below ``rank_tol`` times the largest row norm
            counts as free).
        feas_tol: inequality violation accepted from an unconstrained stage minimiser.
        fast_path: try each stage's unconstrained minimiser before calling the backend.
        working_set: give the backend only the inequality rows that matter (those the
            unconstrained minimiser violates and those active at the stage's previous
            solution), checking the others at its solution (exact; see
            :meth:`~ocra_optim.prioritization._engine.StageEngine.solve`).
    """

    def __init__(
        self,
        solver: str = "quadprog",
        *,
        solver_options: Mapping[str, Any] | None = None,
        rank_tol: float = 1e-9,
        feas_tol: float = 1e-9,
        fast_path: bool = True,
        working_set: bool = True,
    ) -> None:
        self.rank_tol = _positive(rank_tol, "rank_tol")
        self.feas_tol = _positive(feas_tol, "feas_tol")
        self.engine = StageEngine(
            solver, solver_options, feas_tol=self.feas_tol, fast_path=fast_path,
            working_set=working_set,
        )
        #: the :func:`time.perf_counter` time the call in progress must start no stage
        #: after (the ``deadline`` argument of ``solve``; None: no bound)
        self.deadline: float | None = None

    def _past_deadline(self) -> bool:
        """Whether the call in progress has passed its deadline."""
        return deadline_passed(self.deadline)

    def _stopped(
        self, problem: PrioritizedProblem, x: np.ndarray, stages: list[StageReport],
        groups: Sequence[Rows], started: float, label: str, primal_residual: float | None,
        above: str = "levels above it",
    ) -> PrioritizedSolution:
        """The degraded solution of a cascade whose deadline passed before stage ``label``:
        ``x``, the solution of the stages before it."""
        note = f"{budget_note(label)}; the solution of the {above} is used"
        return self._finish(problem, x, stages, groups, started, note,
                            primal_residual=primal_residual)

    @property
    def fast_path(self) -> bool:
        """Whether stages try their unconstrained minimiser first."""
        return self.engine.fast_path

    @fast_path.setter
    def fast_path(self, value: bool) -> None:
        self.engine.fast_path = bool(value)

    @property
    def working_set(self) -> bool:
        """Whether the backend sees only the rows that matter."""
        return self.engine.working_set

    @working_set.setter
    def working_set(self, value: bool) -> None:
        self.engine.working_set = bool(value)

    def reset(self) -> None:
        """Drop the backends' warm starts and working sets."""
        self.engine.reset()

    # ------------------------------------------------------------------ helpers
    def _start(
        self, problem: PrioritizedProblem
    ) -> tuple[Subspace, Inequalities] | PrioritizedSolution:
        started = self.engine.start(problem.base, self.rank_tol)
        if isinstance(started, str):
            return self._failure(problem, SolveStatus.INFEASIBLE, started, [], 0.0)
        return started

    @staticmethod
    def _failure(
        problem: PrioritizedProblem, status: SolveStatus, message: str,
        stages: list[StageReport], started: float,
    ) -> PrioritizedSolution:
        return PrioritizedSolution(
            x=np.full(problem.n, np.nan), status=status, message=message, stages=stages,
            iterations=sum(s.iterations for s in stages),
            seconds=time.perf_counter() - started if started else 0.0,
        )

    @staticmethod
    def _finish(
        problem: PrioritizedProblem, x: np.ndarray, stages: list[StageReport],
        groups: Sequence[Rows], started: float, note: str = "",
        primal_residual: float | None = None,
    ) -> PrioritizedSolution:
        """The solution; ``primal_residual`` when the caller already knows it (a stage's
        check covered every base constraint), else computed."""
        if primal_residual is None:
            primal_residual = problem.base.primal_residual(x)
        return PrioritizedSolution(
            x=x,
            status=SolveStatus.SOLVED,
            message=note,
            stages=stages,
            residuals=problem.residual_norms(x, groups),
            iterations=sum(s.iterations for s in stages),
            primal_residual=primal_residual,
            degraded=bool(note),
            seconds=time.perf_counter() - started,
        )


class CascadeStrategy(PrioritizationStrategy):
    """A strategy that solves stages one after the other, each on its predicted active set
    first (see :mod:`._predicted`), the nullspace cascade otherwise.

    Args:
        predict: try every stage as one QP over ``x``, held task values as equalities, on
            the active set its previous solution had; the nullspace cascade runs whenever
            a stage's prediction is not its optimum.
        Other arguments: see :class:`PrioritizationStrategy`.
    """

    def __init__(self, solver: str = "quadprog", *, predict: bool = True,
                 **options: Any) -> None:
        super().__init__(solver, **options)
        self.predict = bool(predict)
        self.predicted = PredictedStages(self.feas_tol)
        #: which cascade answered the last call: ``"predicted"`` or ``"nullspace"``
        self.method = ""

    @property
    def methods(self) -> dict[str, int]:
        """How many calls each cascade answered."""
        return self.predicted.counts

    def reset(self) -> None:
        super().reset()
        self.predicted.reset()

    def _answered(self, predicted: bool) -> None:
        self.method = "predicted" if predicted else "nullspace"
        self.predicted.answered(predicted)


def gather(rows: Sequence[Rows], m: int) -> Rows:
    """One row selection for the union of ``rows`` (a slice when they are contiguous)."""
    if not rows:
        return slice(0, 0)
    if all(isinstance(sel, slice) and sel.step in (None, 1) for sel in rows):
        spans = [sel.indices(m)[:2] for sel in rows]  # type: ignore[union-attr]
        if all(spans[i][1] == spans[i + 1][0] for i in range(len(spans) - 1)):
            return slice(spans[0][0], spans[-1][1])
    parts = [np.arange(m)[sel] if isinstance(sel, slice) else np.asarray(sel, dtype=int)
             for sel in rows]
    idx = np.concatenate(parts)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx
