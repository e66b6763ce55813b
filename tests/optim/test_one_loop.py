"""WOCRA's solver and every cascade stage run the same working-set loop."""

from __future__ import annotations

import numpy as np

from ocra_optim import WorkingSetSolver, get_solver
from ocra_optim.prioritization import HierarchicalStrategy, PrioritizedProblem, _engine
from ocra_optim.solvers import working_set

from .qp_cases import known_qp


def test_one_loop_one_margin_one_round_limit(monkeypatch):
    calls = []
    loop = working_set.working_set_rounds

    def counted(*args, **kwargs):
        calls.append(args[3] if len(args) > 3 else kwargs.get("max_rounds"))
        return loop(*args, **kwargs)

    monkeypatch.setattr(working_set, "working_set_rounds", counted)
    monkeypatch.setattr(_engine, "working_set_rounds", counted)
    problem, x_star = known_qp(2, n=20, n_eq=4, n_in=30, n_active_in=(4, 4))
    sol = WorkingSetSolver(get_solver("quadprog"), predict=False).solve(problem)
    assert sol.ok and np.abs(sol.x - x_star).max() < 1e-8
    rng = np.random.default_rng(0)
    rows = rng.standard_normal((5, problem.n))
    strategy = HierarchicalStrategy(predict=False)
    out = strategy.solve(PrioritizedProblem(problem, rows, rows @ x_star + 1.0,
                                            np.ones(5)), [slice(0, 5)])
    assert out.ok
    assert len(calls) >= 2  # the solver and the stage both went through the loop
    assert set(calls) == {working_set.MAX_ROUNDS}
    assert _engine.StageEngine.active_margin == working_set.WORKING_SET_MARGIN
