"""The hybrid controller: generalized hierarchical control with priority coefficients.

Every pair of tasks ``(i, j)`` has a coefficient ``alpha(i, j)`` in [0, 1]: how strictly
``i`` is above ``j`` (Liu, Tan, Padois, "Generalized hierarchical control", Autonomous Robots
40(1), 2016). 0: ``i`` and ``j`` are weighted together; 1: ``i`` is strictly above ``j``;
in between, a blend. The tasks are kept in a priority order (by level, then by the order they
were added, unless :meth:`HybridController.set_priority` swapped two of them) and
``alpha(i, j)`` is non-zero only when ``i`` comes first. By default the coefficients follow
the levels: ``alpha(i, j) = 1`` when ``i``'s level is higher (a smaller number) than ``j``'s,
0 otherwise, which makes the controller equal to :class:`~.hocra.HocraController`; with every
coefficient 0 it equals :class:`~.wocra.WocraController`. See
:mod:`ocra_optim.prioritization.generalized` for the cascade that has these two limits
exactly and is continuous in between.

Changes at run time (time advances by ``dt`` per :meth:`compute`):

* :meth:`HybridController.set_priority`: ramp a coefficient;
* :meth:`HybridController.set_level`: move a task to another level through the
  coefficients. The controller plans a path on which every change is continuous: the task's
  coefficients to the tasks it passes ramp to 0, the two swap places in the order where
  that is exact (see :meth:`HybridController.plan_move`), and the coefficients ramp to the
  values of the new level. Where no such path exists (fractional coefficients in the way) it
  blends the solutions of the old and the new configuration, like HOCRA.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import Any

import numpy as np

from ocra_optim.prioritization import (
    GeneralizedHierarchicalStrategy,
    PrioritizationStrategy,
    PrioritizedProblem,
    PrioritizedSolution,
)
from ocra_utils import InvalidValueError

from ..model import RobotModel
from ..tasks.base import Task
from ..transitions import Action, Ramp, Sequence, Transition, check_duration
from .hocra import CascadeController

__all__ = ["HybridController"]

Pair = tuple[str, str]


def _coefficient(value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidValueError(f"priority coefficient: expected a number in [0, 1], got "
                                f"{value!r:.80}")
    a = float(value)
    if not (0.0 <= a <= 1.0):
        raise InvalidValueError(f"priority coefficient: expected a number in [0, 1], got {value!r}")
    return a


class HybridController(CascadeController):
    """Generalized hierarchical controller (see the module documentation).

    Args:
        model: the robot model.
        Other arguments: see :class:`~.hocra.CascadeController`.

    Example::

        ctrl = HybridController(model)            # coefficients from the levels
        ...
        ctrl.set_priority("r_hand", "posture", 0.0, duration=0.5)   # weighted, smoothly
        ctrl.set_level("l_hand", 2, duration=0.5)                    # demoted, smoothly
    """

    def __init__(self, model: RobotModel, **kwargs: Any) -> None:
        self._order: list[str] = []
        self._overrides: dict[Pair, float] = {}
        self._alpha_live: np.ndarray | None = None
        super().__init__(model, **kwargs)

    def _new_strategy(self, solver: str, predict: bool, **options: Any
                      ) -> PrioritizationStrategy:
        return GeneralizedHierarchicalStrategy(solver, predict=predict, **options)

    # ================================================================== order, coefficients
    def _sync_order(self) -> list[str]:
        """The priority order of every task (stable by level) and the valid overrides."""
        tasks = self._tasks
        order = [n for n in self._order if n in tasks]
        known = set(order)
        order += [n for n in tasks if n not in known]
        order.sort(key=lambda n: tasks[n].level)  # stable
        self._order = order
        pos = {n: i for i, n in enumerate(order)}
        for pair in list(self._overrides):
            i, j = pair
            if i not in pos or j not in pos or pos[i] >= pos[j]:
                del self._overrides[pair]
        return order

    @property
    def order(self) -> list[str]:
        """Every task's name, highest priority first."""
        return list(self._sync_order())

    def _default(self, i: str, j: str) -> float:
        return 1.0 if self._tasks[i].level < self._tasks[j].level else 0.0

    def priority(self, i: str, j: str) -> float:
        """``alpha(i, j)``: how strictly task ``i`` is above task ``j`` (0 if ``j`` comes
        first in the order)."""
        self.get_task(i)
        self.get_task(j)
        order = self._sync_order()
        if i == j or order.index(i) > order.index(j):
            return 0.0
        return self._overrides.get((i, j), self._default(i, j))

    def priority_matrix(self, names: list[str] | None = None) -> tuple[list[str], np.ndarray]:
        """``(names, alpha)``: the coefficients between ``names`` (default: every task) in
        priority order."""
        order = self._sync_order()
        if names is not None and (isinstance(names, str) or not isinstance(names, Iterable)
                                  or not all(isinstance(n, str) for n in names)):
            raise InvalidValueError(f"priority_matrix: expected a list of task names or None, "
                                    f"got {names!r:.80}")
        chosen = order if names is None else [n for n in order if n in set(names)]
        return chosen, self._matrix(chosen, self._overrides, self._default)

    @staticmethod
    def _matrix(
        names: list[str], overrides: dict[Pair, float], default: Callable[[str, str], float]
    ) -> np.ndarray:
        n = len(names)
        a = np.zeros((n, n))
        for p in range(n):
            for q in range(p + 1, n):
                pair = (names[p], names[q])
                a[p, q] = overrides.get(pair, default(*pair))
        return a

    def _set_override(self, pair: Pair, value: float) -> None:
        self._overrides[pair] = float(value)
        self._alpha_live = None

    # ================================================================== layout and solving
    def _priority_order(self, cost_tasks: list[Task]) -> list[Task]:
        pos = {n: i for i, n in enumerate(self._sync_order())}
        self._alpha_live = None
        return sorted(cost_tasks, key=lambda t: pos[t.name])

    def _snapshot(self) -> Hashable:
        self._sync_order()
        levels = tuple(sorted((n, t.level) for n, t in self._tasks.items()))
        return (tuple(self._order), levels, tuple(sorted(self._overrides.items())))

    def _stage_timing_key(self, label: str) -> str:
        keys = self._stage_keys  # per layout (a level change lays out again)
        key = keys.get(label)
        if key is None:
            task = self._tasks.get(label)
            key = keys[label] = f"level{task.level}" if task is not None else label
        return key

    def _solve_config(
        self, strategy: PrioritizationStrategy, problem: PrioritizedProblem,
        config: Hashable | None,
    ) -> PrioritizedSolution:
        if config is None:  # the live order: names and row groups of the layout
            names = self._term_names
            if self._alpha_live is None or self._alpha_live.shape[0] != len(names):
                self._alpha_live = self._matrix(names, self._overrides, self._default)
            return strategy.solve(problem, self._term_groups, self._alpha_live,  # type: ignore[call-arg]
                                  labels=names, validate=False, deadline=self._deadline)
        order, levels, overrides = config  # type: ignore[misc]
        frozen_levels = dict(levels)
        present = set(self._term_rows)
        names = [n for n in order if n in present]
        names += [t.name for t in self._terms if t.name not in set(names)]

        def default(i: str, j: str) -> float:
            li = frozen_levels.get(i, self._tasks[i].level)
            lj = frozen_levels.get(j, self._tasks[j].level)
            return 1.0 if li < lj else 0.0

        alpha = self._matrix(names, dict(overrides), default)
        return strategy.solve(problem, [self._term_rows[n] for n in names], alpha,  # type: ignore[call-arg, attr-defined]
                              labels=names, validate=False, deadline=self._deadline)

    # ================================================================== run-time changes
    def _cancel_involving(self, name: str) -> None:
        for key in list(self.transitions.keys()):
            if (isinstance(key, tuple) and key and key[0] in ("priority", "move")
                    and name in key[1:]):
                self.transitions.cancel(key)

    def set_priority(self, i: str, j: str, alpha: float, duration: float = 0.0, *,
                     profile: str = "linear") -> None:
        """Set ``alpha(i, j)`` (``i`` above ``j`` by ``alpha``), at once or over ``duration``.

        If ``j`` comes before ``i`` in the order, ``i`` can be put above ``j`` only when both
        are at the same level: the order is changed on the way (see :meth:`plan_move`).
        """
        ti, tj = self.get_task(i), self.get_task(j)
        if i == j:
            raise InvalidValueError(f"set_priority: a task has no priority over itself ({i!r})")
        alpha = _coefficient(alpha)
        duration = check_duration(duration)
        order = self._sync_order()
        if order.index(i) < order.index(j):
            key = ("priority", i, j)
            self.transitions.cancel(key)
            start = self.priority(i, j)
            if duration == 0.0:
                self._set_override((i, j), alpha)
                return
            self.transitions.start(key, Ramp(start, alpha, duration,
                                             lambda v: self._set_override((i, j), v),
                                             profile=profile))
            return
        if alpha == 0.0:
            return  # j is first: alpha(i, j) is 0 already
        if ti.level != tj.level:
            raise InvalidValueError(
                f"set_priority: {i!r} (level {ti.level}) is below {j!r} (level {tj.level}); "
                f"move it with set_level first"
            )
        new_order = [n for n in order if n != i]
        new_order.insert(new_order.index(j), i)
        values = {p: v for p, v in self._pairs_of(i).items()}

        def final(pair: Pair) -> float:
            if pair == (i, j):
                return alpha
            return values.get(pair, 0.0)  # swapped pairs are 0 on the way

        if not self._move(i, new_order, final, duration, profile, ti.level, f"{i}>{j}"):
            raise InvalidValueError(
                f"set_priority: {i!r} cannot be put above {j!r} continuously (fractional "
                "coefficients of tasks in between); set them to 0 or 1 first"
            )

    def set_level(self, name: str, level: int, duration: float = 0.0, *,
                  profile: str = "linear") -> None:
        """Move a task to ``level``, at once or over ``duration`` seconds (see the module
        documentation). The task's explicit coefficients are replaced by the new level's."""
        task = self.get_task(name)
        level = Task._check_level(level)
        duration = check_duration(duration)
        self._cancel_involving(name)
        order = self._sync_order()
        if duration == 0.0 or (level == task.level and not self._pairs_overridden(name)):
            self._drop_overrides(name)
            task.level = level
            return
        levels = {n: t.level for n, t in self._tasks.items()}
        levels[name] = level
        new_order = sorted(order, key=lambda n: levels[n])  # stable

        def final(pair: Pair) -> float:
            return 1.0 if levels[pair[0]] < levels[pair[1]] else 0.0

        if self._move(name, new_order, final, duration, profile, level, name):
            return
        self._start_blend(duration, profile)  # no continuous path: blend the solutions
        self._drop_overrides(name)
        task.level = level

    # ------------------------------------------------------------------ planning
    def _pairs_of(self, m: str) -> dict[Pair, float]:
        order = self._sync_order()
        pos = order.index(m)
        out: dict[Pair, float] = {}
        for k, n in enumerate(order):
            if n == m:
                continue
            pair = (n, m) if k < pos else (m, n)
            out[pair] = self.priority(*pair)
        return out

    def _pairs_overridden(self, m: str) -> bool:
        return any(m in pair for pair in self._overrides)

    def _drop_overrides(self, m: str) -> None:
        for pair in [p for p in self._overrides if m in p]:
            del self._overrides[pair]
        self._alpha_live = None

    def plan_move(
        self, m: str, new_order: list[str], final: Callable[[Pair], float]
    ) -> list[tuple[str, Any]] | None:
        """The steps that move task ``m`` to its place in ``new_order`` continuously.

        Only ``m`` moves. It passes its neighbours one at a time; swapping adjacent tasks
        ``a, b`` (``a`` first) changes nothing when ``alpha(a, b) = 0`` and every task ``k``
        before them has ``alpha(k, a) = alpha(k, b)`` in {0, 1} (both stages then see the
        same costs and the same held values). Before each swap, the coefficients of ``m``
        that break this ramp to the values that satisfy it (``("ramp", {pair: value})``),
        then ``("swap", (a, b))``; at the end ``m``'s coefficients ramp to ``final(pair)``.
        Returns None when a condition cannot be met by changing ``m``'s coefficients (a
        fractional coefficient between other tasks).
        """
        self.get_task(m)
        order = self._sync_order()[:]
        if not isinstance(new_order, list) or sorted(map(str, new_order)) != sorted(order):
            raise InvalidValueError(f"plan_move: expected new_order to be a list of every "
                                    f"task's name ({len(order)}), got {new_order!r:.80}")
        if not callable(final):
            raise InvalidValueError(f"plan_move: expected final to be a function of a pair "
                                    f"of names, got {final!r:.80}")
        value = self._pairs_of(m)

        def get(pair: Pair) -> float:
            if m in pair:
                return value.get(pair, 0.0)
            return self.priority(*pair)

        steps: list[tuple[str, Any]] = []
        pos, target = order.index(m), new_order.index(m)
        while pos != target:
            a, b = (m, order[pos + 1]) if target > pos else (order[pos - 1], m)
            prep: dict[Pair, float] = {}
            if get((a, b)) != 0.0:
                prep[(a, b)] = 0.0
            for k in order[: order.index(a)]:
                mine, other = ((k, a), (k, b)) if a == m else ((k, b), (k, a))
                want = get(other)
                if want not in (0.0, 1.0):
                    return None
                if get(mine) != want:
                    prep[mine] = want
            if prep:
                steps.append(("ramp", prep))
                value.update(prep)
            steps.append(("swap", (a, b)))
            value.pop((a, b), None)
            value[(b, a)] = 0.0
            i = order.index(a)
            order[i], order[i + 1] = b, a
            pos = order.index(m)
        last: dict[Pair, float] = {}
        for k, n in enumerate(order):
            if n == m:
                continue
            pair = (n, m) if k < pos else (m, n)
            f = _coefficient(final(pair))
            if get(pair) != f:
                last[pair] = f
        if last:
            steps.append(("ramp", last))
        return steps

    def _move(
        self, m: str, new_order: list[str], final: Callable[[Pair], float], duration: float,
        profile: str, level: int, label: str,
    ) -> bool:
        """Run :meth:`plan_move` as a transition; False when there is no continuous path."""
        steps = self.plan_move(m, new_order, final)
        if steps is None:
            return False
        self._cancel_involving(m)
        for pair, v in self._pairs_of(m).items():  # pin m's coefficients on the way
            self._set_override(pair, v)
        ramps = sum(1 for kind, _ in steps if kind == "ramp")
        phase = duration / ramps if ramps else 0.0
        task = self._tasks[m]
        current = dict(self._pairs_of(m))
        chain: list[Transition] = []
        for kind, data in steps:
            if kind == "ramp":
                starts = {p: current.get(p, 0.0) for p in data}
                chain.append(self._ramp_pairs(starts, dict(data), phase, profile))
                current.update(data)
            else:
                a, b = data
                chain.append(Action(lambda a=a, b=b: self._swap(m, a, b)))
                current.pop((a, b), None)
                current[(b, a)] = 0.0

        def finish() -> None:
            if task.level != level:
                task.level = level
            for pair in [p for p in self._overrides if m in p]:
                if pair[0] in self._tasks and pair[1] in self._tasks and \
                        self._overrides[pair] == self._default(*pair):
                    del self._overrides[pair]
            self._alpha_live = None

        chain.append(Action(finish))
        if phase == 0.0:  # nothing to ramp: apply at once
            for step in chain:
                step.advance(0.0)
            return True
        self.transitions.start(("move", m, label), Sequence(chain))
        return True

    def _ramp_pairs(self, starts: dict[Pair, float], ends: dict[Pair, float], duration: float,
                    profile: str) -> Ramp:
        pairs = list(ends)
        s0 = np.array([starts[p] for p in pairs])
        s1 = np.array([ends[p] for p in pairs])

        def apply(values: np.ndarray) -> None:
            for p, v in zip(pairs, np.atleast_1d(values), strict=True):
                self._set_override(p, float(v))

        return Ramp(s0, s1, duration, apply, profile=profile)

    def _swap(self, m: str, a: str, b: str) -> None:
        """Swap adjacent tasks ``a`` (first) and ``b``; keep the order sorted by level."""
        order = self._sync_order()
        if a not in order or b not in order:
            return  # removed on the way
        i = order.index(a)
        if i + 1 >= len(order) or order[i + 1] != b:
            return  # the tasks changed on the way (another move); the next layout sorts it out
        self._overrides.pop((a, b), None)
        order[i], order[i + 1] = b, a
        self._overrides[(b, a)] = 0.0
        task = self._tasks[m]
        other = self._tasks[b if m == a else a]
        moved_down = m == a and other.level > task.level
        moved_up = m == b and other.level < task.level
        if moved_down or moved_up:  # keep the order sorted by level
            task.level = other.level
        self._alpha_live = None
        self._dirty = True
