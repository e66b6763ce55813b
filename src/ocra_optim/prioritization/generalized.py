r"""Generalized hierarchical prioritization: priority coefficients between tasks, in [0, 1].

After Liu, Tan and Padois, "Generalized hierarchical control", Autonomous Robots 40(1), 2016
(GHC): a priority matrix ``alpha`` whose entry ``alpha[i, j]`` says how strictly task ``i``
is above task ``j``: 0 weighted together, 1 strictly above, in between a blend. GHC builds a
*generalized projector* ``P = I - U^T diag(alpha) U`` from the higher tasks' rows and sums
projected per-task inputs in one QP; that reproduces neither the exact weighted nor the
exact lexicographic solution at its limits, and a soft projector (``alpha < 1``) is
invertible, so in an acceleration QP it would not restrict anything. Here the same
coefficients act inside a cascade, which makes both limits exact.

**The cascade.** Tasks ``0..N-1`` are in a fixed priority order and ``alpha[i, j]`` is
given for ``i < j`` (zero otherwise). ``f_k = 0.5 ||A_k x - r_k||^2_{W_k}``, ``R`` the
regularisation, ``X`` the hard constraints. Stage ``s`` (task ``s``) sorts the tasks above
it by their coefficient towards ``s``: held ``H = {k : alpha_ks = 1}``, partial
``P = {k : 0 < alpha_ks < 1}``, free ``F = {k : alpha_ks = 0}``, and with ``x_{s-1}`` the
previous stage's solution solves

.. math::

    \tilde x_s = \arg\min_{x \in X} \; f_s + \sum_{k \in F \cup P} f_k + R
    \quad \text{s.t.} \quad A_k x = A_k x_{s-1} \;\; (k \in H)

the stage as if the partial tasks were weighted together with ``s``. If ``P`` is empty,
``x_s = \tilde x_s``. Otherwise each partial task's value is set to the blend

.. math::

    t_k = \alpha_{ks} A_k x_{s-1} + (1 - \alpha_{ks}) A_k \tilde x_s

between the value the stages above left it at (as if strictly above) and its value in the
weighted compromise, and

.. math::

    x_s = \arg\min_{x \in X} \; f_s + \sum_{k \in F} f_k + R
    \quad \text{s.t.} \quad A_k x = A_k x_{s-1} \; (k \in H), \quad
    A_k x = t_k \; (k \in P)

The solution is that of the last stage.

* ``alpha = 0`` everywhere: the last stage holds nothing and carries every task with its
  full weight: exactly the weighted problem.
* ``alpha`` binary and consistent with integer levels (1 from every task to every task of
  a lower level, 0 within a level): each stage holds the task values of all higher levels
  and weighs its own level's tasks fully: exactly the strict cascade (see below why the
  stages of all but the last task of a level can be skipped).
* In between, a partial task's value moves linearly with its coefficient from the weighted
  compromise to the strict one. At ``alpha = 0`` the blend is ``A_k \tilde x_s`` and
  ``\tilde x_s`` itself is optimal (it meets the constraint and minimises a cost that
  differs by ``f_k``, constant on it); at ``alpha = 1`` it is the strict hold. The stage is
  always feasible: ``alpha x_{s-1} + (1 - alpha) \tilde x_s`` meets every constraint when
  the partial coefficients of a stage are equal (both points are feasible, the set is
  convex); with different ones the blended values are first imposed in least squares (an
  extra stage of the same engine) and then held. The solution of a strictly convex QP is
  continuous in the right-hand sides of its equalities, so the result is continuous in the
  coefficients, and the task values move at a rate set by the coefficients alone (no
  stiffness to tune, nothing concentrated near ``alpha = 1``). A stage with partial
  coefficients costs two or three solves instead of one.

**Skipped stages.** Stage ``s``'s solution reaches the rest of the cascade only through the
next computed stage ``c``, which reads ``A_k x_s`` for its held and partial tasks ``K = {k :
alpha[k, c] > 0}``. If ``s`` is not in ``K`` and stage ``s`` holds every ``k in K`` hard
(``alpha[k, s] = 1``), then ``A_k x_s = A_k x_{s-1}`` and stage ``s`` changes nothing ``c``
sees: it is skipped. With level-consistent binary coefficients this leaves one stage per
level; with all zero, one stage.

**Predicted stages** (``predict=True``, the default). As for the strict cascade (see
:mod:`.hierarchical`), every computed stage is first tried as one QP over ``x`` with its held
values (hard and blended) as equality rows, on the active set that stage had at its
previous solution, and accepted only at its KKT optimum; if any stage is not, the call runs
the nullspace cascade above, whose stage solutions teach the predictors.
"""

from __future__ import annotations

import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocra_utils import InvalidValueError, ShapeError

from ..solution import SolveStatus
from ._engine import Subspace, reduced_cost
from ._predicted import Held, held_rows
from .base import CascadeStrategy, budget_note, gather
from .problem import PrioritizedProblem, PrioritizedSolution, Rows, StageReport

__all__ = ["GeneralizedHierarchicalStrategy"]


def _count(rows: Rows, m: int) -> int:
    if isinstance(rows, slice):
        return len(range(*rows.indices(m)))
    return int(np.asarray(rows).size)


@dataclass(eq=False)
class _Stage:
    """One computed stage of the plan: its term ``s``, the terms it holds strictly
    (``hard``), blends (``part``) and minimises (``own``), and their row selections."""

    s: int
    hard: tuple[int, ...]
    part: tuple[int, ...]
    own: tuple[int, ...]
    rows: Rows  # the own terms' rows
    hard_rows: Rows | None  # the strictly held terms' rows
    prow: Rows | None = None  # the blended terms' rows
    coef: np.ndarray | None = None  # their coefficients, row by row
    blend: float | None = None  # the one coefficient, when all blended terms share it
    rest: Rows | None = None  # the own rows minus the blended ones (the blend stage)


def _rows_key(rows: Rows) -> Hashable:
    if isinstance(rows, slice):
        return (rows.start, rows.stop, rows.step)
    return np.asarray(rows).tobytes()


class GeneralizedHierarchicalStrategy(CascadeStrategy):
    """The generalized cascade of the module documentation.

    Args:
        predict: solve every stage over ``x`` on the active set its previous solution had,
            held task values as equalities (see "Predicted stages" in the module
            documentation); the nullspace cascade runs whenever a stage's prediction is not
            its optimum.
        Other arguments: see :class:`~ocra_optim.prioritization.base.CascadeStrategy`.
    """

    def __init__(self, solver: str = "quadprog", **options: Any) -> None:
        super().__init__(solver, **options)
        self._plan_cache: tuple[Hashable, list[_Stage]] | None = None

    # ------------------------------------------------------------------ coefficients
    @staticmethod
    def check_alpha(alpha: np.ndarray, n_terms: int) -> np.ndarray:
        """``alpha`` as a float (N, N) array; raise if it is not strictly upper triangular
        with entries in [0, 1]."""
        a = np.asarray(alpha, dtype=float)
        if a.shape != (n_terms, n_terms):
            raise ShapeError(f"alpha: expected shape ({n_terms}, {n_terms}), got {a.shape}")
        if not (bool(np.all(a >= 0.0)) and bool(np.all(a <= 1.0))):  # NaN fails too
            raise InvalidValueError("alpha: expected entries in [0, 1]")
        lower = np.tril(a)
        if lower.any():
            i, j = (int(v) for v in np.argwhere(lower != 0.0)[0])
            raise InvalidValueError(
                f"alpha[{i}, {j}] = {a[i, j]:g}: only i < j may be non-zero (the terms are "
                "given in priority order; reorder them to put a task above an earlier one)"
            )
        return a

    @staticmethod
    def plan(alpha: np.ndarray) -> list[int]:
        """The stages that are computed (the others are skipped, see the module doc)."""
        n = alpha.shape[0]
        if n == 0:
            return []
        stages = [n - 1]
        need = [k for k in range(n - 1) if alpha[k, n - 1] > 0.0]
        for s in range(n - 2, -1, -1):
            if s not in need and all(alpha[k, s] >= 1.0 for k in need):
                continue
            stages.append(s)
            need = [k for k in range(s) if alpha[k, s] > 0.0]
        return stages[::-1]

    def _stage_plan(self, terms: list[Rows], a: np.ndarray, m: int) -> list[_Stage]:
        """The computed stages, with their task sets and row selections: one plan that
        both the predicted and the nullspace cascade walk (cached while ``alpha`` and the
        terms' rows stay the same)."""
        key = (a.tobytes(), a.shape[0], m, tuple(_rows_key(t) for t in terms))
        cached = self._plan_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        cols = a.T.tolist()  # cols[s][k] = alpha[k, s]
        out: list[_Stage] = []
        for s in self.plan(a):
            col = cols[s]
            hard = tuple(k for k in range(s) if col[k] >= 1.0)
            part = tuple(k for k in range(s) if 0.0 < col[k] < 1.0)
            own = tuple(k for k in range(s) if k not in hard) + (s,)
            stage = _Stage(s=s, hard=hard, part=part, own=own,
                           rows=gather([terms[k] for k in own], m),
                           hard_rows=gather([terms[k] for k in hard], m) if hard else None)
            if part:
                stage.prow = gather([terms[k] for k in part], m)
                stage.coef = np.repeat([col[k] for k in part],
                                       [_count(terms[k], m) for k in part])
                if len({col[k] for k in part}) == 1:
                    stage.blend = col[part[0]]
                stage.rest = gather([terms[k] for k in own if k not in part], m)
            out.append(stage)
        self._plan_cache = (key, out)
        return out

    # ------------------------------------------------------------------ solve
    def solve(
        self, problem: PrioritizedProblem, terms: Sequence[Rows], alpha: np.ndarray,
        labels: Sequence[str] | None = None, *, validate: bool = True,
        deadline: float | None = None,
    ) -> PrioritizedSolution:
        """Solve with ``terms`` (row selections, in priority order) and coefficients ``alpha``.

        The solution's ``residuals`` are the terms' weighted residual norms at ``x``; its
        ``stages`` are the solves made (a stage with partial coefficients makes two or three,
        labelled ``"<term>"``, ``"<term>/blend"``, ``"<term>/targets"``). ``validate=False``
        skips :meth:`check_alpha` (for callers that build ``alpha`` valid by construction).
        ``deadline``: no solve but the first stage's starts after it (see :mod:`.base`).
        """
        started = time.perf_counter()
        self.deadline = deadline
        terms = list(terms)
        n_terms = len(terms)
        a = self.check_alpha(alpha, n_terms) if validate else alpha
        names = list(labels) if labels is not None else [f"task {k}" for k in range(n_terms)]
        plan = self._stage_plan(terms, a, problem.m)
        if plan and self.predict and self.predicted.count_down_pause():
            solved = self._solve_predicted(problem, terms, a, plan, names, started)
            if solved is not None:
                self._answered(True)
                return solved
        self._answered(False)
        begun = self._start(problem)
        if isinstance(begun, PrioritizedSolution):
            return begun
        sub0, ineq = begun
        m = problem.m
        # what each computed stage was, over x, for the predictors to learn from
        learned: list[tuple[Hashable, Rows, np.ndarray | None, Held, np.ndarray]] = []
        if not plan:  # no task: the regularisation alone
            H_y, g_y, _M = reduced_cost(problem.base, sub0, problem.A[:0], problem.r[:0],
                                        problem.w[:0])
            x, report = self.engine.solve(0, "regularisation", sub0, H_y, g_y, ineq,
                                          deadline=deadline)
            if x is None:
                return self._failure(problem, report.status, report.message, [report], started)
            return self._finish(problem, x, [report], [], started)
        stages: list[StageReport] = []
        x_prev = sub0.x0
        prev_sub, prev_hard = sub0, frozenset[int]()
        prev_own: list[int] = []
        prev_M: np.ndarray | None = None
        prev_rows: Rows = slice(0, 0)
        x: np.ndarray | None = None
        note = ""

        def run(key: object, label: str, sub: Subspace, rows: Rows,
                targets: np.ndarray | None = None,
                since: float | None = None) -> tuple[np.ndarray | None, np.ndarray]:
            t = time.perf_counter() if since is None else since
            if x is not None and self._past_deadline():  # nothing starts after it
                stages.append(StageReport(label=label, status=SolveStatus.MAX_ITER,
                                          message=budget_note(label)))
                return None, problem.A[:0]
            r = problem.r[rows] if targets is None else targets
            H_y, g_y, M = reduced_cost(problem.base, sub, problem.A[rows], r, problem.w[rows])
            xs, report = self.engine.solve(key, label, sub, H_y, g_y, ineq,
                                           relax=x is not None, deadline=deadline)
            report.seconds = time.perf_counter() - t
            stages.append(report)
            return xs, M

        def held(sub: Subspace, rows: Rows, at: np.ndarray,
                 BZ: np.ndarray | None = None) -> Subspace:
            B = problem.A[rows]
            keep = problem.w[rows] > 0
            if not keep.all():
                B = B[keep]
                BZ = None if BZ is None else BZ[keep]
            return sub.restricted(B, at, self.rank_tol, BZ=BZ)[0]

        for st in plan:
            t_stage = time.perf_counter()  # the held subspace counts to the stage's time
            s, hard, part, own = st.s, frozenset(st.hard), st.part, list(st.own)
            if prev_hard <= hard:
                sub, new = prev_sub.moved_to(x_prev), sorted(hard - prev_hard)
            else:
                sub, new = sub0.moved_to(x_prev), sorted(hard)
            if new:
                reuse = new == prev_own and sub.Z is prev_sub.Z and prev_M is not None
                rows = prev_rows if reuse else gather([terms[k] for k in new], m)
                sub = held(sub, rows, x_prev, prev_M if reuse else None)
            held_sub = sub
            rows = st.rows
            xs, M = run(s, names[s], sub, rows, since=t_stage)
            held_x: Held = ([held_rows(problem, st.hard_rows, x_prev)]
                            if st.hard_rows is not None else [])
            if xs is not None:
                learned.append((s, rows, None, held_x, xs))
            if xs is not None and part:
                # blend the partial tasks' values between x_prev (strict) and xs (weighted)
                prow, coef = st.prow, st.coef
                assert prow is not None and coef is not None
                A_p = problem.A[prow]
                targets = coef * (A_p @ x_prev) + (1.0 - coef) * (A_p @ xs)
                if st.blend is not None:
                    c = st.blend
                    at = c * x_prev + (1.0 - c) * xs  # meets every blended value
                else:
                    at, _M = run((s, "targets"), f"{names[s]}/targets", sub, prow, targets)
                    if at is not None:
                        learned.append(((s, "targets"), prow, targets, held_x, at))
                if at is None:
                    xs = None
                else:
                    sub = held(sub, prow, at)
                    assert st.rest is not None
                    rows = st.rest
                    xs, M = run((s, "blend"), f"{names[s]}/blend", sub, rows)
                    if xs is not None:
                        learned.append(((s, "blend"), rows, None,
                                        [*held_x, held_rows(problem, prow, at)], xs))
            if xs is None:
                report = stages[-1]
                if x is None:
                    return self._failure(problem, report.status, report.message, stages, started)
                note = (f"the stage of {names[s]} failed ({report.message}); the solution of "
                        "the stage before it is used")
                break
            x = x_prev = xs
            prev_sub, prev_hard = held_sub, hard
            prev_own, prev_M, prev_rows = (own, M, rows) if not part else ([], None, rows)
        assert x is not None
        if self.predict and not note:
            for key, rows, targets, held_x, xk in learned:
                self.predicted.learn(key, self.predicted.problem(key, problem, rows, targets,
                                                                  held_x), xk)
        return self._finish(problem, x, stages, terms, started, note)

    # ------------------------------------------------------------------ predicted stages
    def _solve_predicted(
        self, problem: PrioritizedProblem, terms: list[Rows], a: np.ndarray,
        plan: list[_Stage], names: list[str], started: float,
    ) -> PrioritizedSolution | None:
        """The plan's stages over ``x`` on their predicted active sets (the same stages,
        held values and blends as the nullspace cascade), or None as soon as one is not
        its optimum."""
        stages: list[StageReport] = []
        x_prev: np.ndarray | None = None
        residual = 0.0

        def stage(key: Hashable, label: str, rows: Rows, targets: np.ndarray | None,
                  held: Held, since: float) -> np.ndarray | None:
            qp = self.predicted.problem(key, problem, rows, targets, held)
            found = self.predicted.solve(key, qp)
            if found is None:
                return None
            nonlocal residual
            xs, residual = found
            stages.append(StageReport(label=label, seconds=time.perf_counter() - since,
                                      dim=problem.n - qp.n_eq))
            return xs

        def given_up(label: str) -> PrioritizedSolution | None:
            """After the deadline, the stages solved so far; else None (nullspace cascade)."""
            if x_prev is not None and self._past_deadline():
                return self._stopped(problem, x_prev, stages, terms, started, label, None,
                                     "stage before it")
            return None

        for st in plan:
            t_stage = time.perf_counter()
            s = st.s
            if x_prev is not None and self._past_deadline():
                return given_up(names[s])
            if x_prev is None and (st.hard or st.part):
                return None  # values held at the hard equalities' own point: nullspace only
            held: Held = []
            if st.hard_rows is not None:
                assert x_prev is not None
                held = [held_rows(problem, st.hard_rows, x_prev)]
            xs = stage(s, names[s], st.rows, None, held, t_stage)
            if xs is None:
                return given_up(names[s])
            if st.part:
                assert x_prev is not None
                prow, coef = st.prow, st.coef
                assert prow is not None and coef is not None
                A_p = problem.A[prow]
                targets = coef * (A_p @ x_prev) + (1.0 - coef) * (A_p @ xs)
                if st.blend is not None:
                    c = st.blend
                    at = c * x_prev + (1.0 - c) * xs
                else:
                    at = stage((s, "targets"), f"{names[s]}/targets", prow, targets, held,
                               time.perf_counter())
                    if at is None:
                        return given_up(names[s])
                assert st.rest is not None
                xs = stage((s, "blend"), f"{names[s]}/blend", st.rest, None,
                           [*held, held_rows(problem, prow, at)], time.perf_counter())
                if xs is None:
                    return given_up(names[s])
            x_prev = xs
        assert x_prev is not None
        return self._finish(problem, x_prev, stages, terms, started, primal_residual=residual)
