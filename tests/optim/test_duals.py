"""Every backend returns the duals, named and signed as qpsolvers does (y, z, z_box)."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_optim import WorkingSetSolver, get_solver

from .qp_cases import known_qp
from .test_solvers import CASES, EXACT, SOLVERS


def _check_signs(problem, sol, tol):
    """Complementarity: a multiplier > 0 only at an active upper side, < 0 at a lower one."""
    scale = 1.0 + np.abs(sol.z).max(initial=0.0)
    if problem.n_in:
        cx = problem.C @ sol.x
        for i, zi in enumerate(sol.z):
            if zi > tol * scale:
                assert abs(cx[i] - problem.u[i]) < 1e-5 * (1 + abs(cx[i])), (i, zi)
            elif zi < -tol * scale:
                assert abs(cx[i] - problem.l[i]) < 1e-5 * (1 + abs(cx[i])), (i, zi)
    if sol.z_box is not None:
        for j, zj in enumerate(sol.z_box):
            if zj > tol * scale:
                assert abs(sol.x[j] - problem.ub[j]) < 1e-5 * (1 + abs(sol.x[j]))
            elif zj < -tol * scale:
                assert abs(sol.x[j] - problem.lb[j]) < 1e-5 * (1 + abs(sol.x[j]))


@pytest.mark.parametrize("name", SOLVERS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_duals_satisfy_stationarity_and_complementarity(name, case):
    solver = get_solver(name, eps_abs=1e-10) if name == "proxsuite" else get_solver(name)
    problem, _ = known_qp(3, **CASES[case])
    sol = solver.solve(problem)
    assert sol.ok, sol.message
    assert sol.y is not None and sol.y.shape == (problem.n_eq,)
    assert sol.z is not None and sol.z.shape == (problem.n_in,)
    if problem.lb is None and problem.ub is None:
        assert sol.z_box is None
    else:
        assert sol.z_box is not None and sol.z_box.shape == (problem.n,)
    size = 1.0 + np.abs(problem.H @ sol.x).max() + np.abs(problem.g).max()
    exact = name in EXACT
    assert sol.dual_residual(problem) < (1e-9 if exact else 1e-6) * size
    _check_signs(problem, sol, 1e-8 if exact else 1e-5)


@pytest.mark.parametrize("name", [n for n in SOLVERS if n != "quadprog"])
def test_duals_agree_with_quadprog(name):
    problem, _ = known_qp(5, **CASES["many_active"])
    ref = get_solver("quadprog").solve(problem)
    sol = (get_solver(name, eps_abs=1e-10) if name == "proxsuite" else get_solver(name)
           ).solve(problem)
    tol = 1e-7 if name in EXACT else 1e-4
    scale = 1.0 + np.abs(ref.z).max()
    for a, b in ((ref.y, sol.y), (ref.z, sol.z), (ref.z_box, sol.z_box)):
        np.testing.assert_allclose(b, a, atol=tol * scale)


def test_the_working_set_solver_returns_the_duals_of_the_whole_problem():
    problem, _ = known_qp(5, **CASES["many_active"])
    ref = get_solver("quadprog").solve(problem)
    ws = WorkingSetSolver(get_solver("quadprog"))
    for stage in ("subset", "predicted"):  # the second solve is answered by the prediction
        sol = ws.solve(problem)
        assert sol.ok and ws.method == stage
        scale = 1.0 + np.abs(ref.z).max()
        for a, b in ((ref.y, sol.y), (ref.z, sol.z), (ref.z_box, sol.z_box)):
            np.testing.assert_allclose(b, a, atol=1e-8 * scale)
