"""Every available QP solver against QPs with a known solution, and on bad problems.

Each test runs for every name in ``available_solvers()`` plus the generic qpsolvers path on
the exact backends (``qpsolvers:quadprog``, ``qpsolvers:daqp``), so the generic adapter is
checked against exact solutions too.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from ocra_optim import (
    QPProblem,
    QPSolver,
    SolveStatus,
    available_solvers,
    get_solver,
)
from ocra_utils import InvalidValueError, OcraError, UnknownSolverError

from .qp_cases import known_qp

AVAILABLE = available_solvers()
_GENERIC_EXACT = [f"qpsolvers:{b}" for b in ("quadprog", "daqp") if b in AVAILABLE]
SOLVERS = AVAILABLE + _GENERIC_EXACT

#: Backends that solve exactly (active-set / dual methods): tight tolerances.
EXACT = {"quadprog", "daqp", "qpsolvers:quadprog", "qpsolvers:daqp"}
#: Backends whose warm start must cut the iterations on an unchanged problem.
WARM = {"proxsuite", "daqp"}


def tolerances(solver: QPSolver) -> tuple[float, float]:
    """(primal residual, distance to x*) a solver must reach on the test problems."""
    if solver.name in EXACT:
        return 1e-9, 1e-8
    if solver.eps_abs is not None and solver.eps_abs <= 1e-9:
        return 1e-8, 1e-6
    return 1e-4, 1e-3  # an iterative backend left at its own (loose) defaults


@pytest.fixture(params=SOLVERS)
def name(request: pytest.FixtureRequest) -> str:
    return request.param


def check_solution(solver: QPSolver, problem: QPProblem, x_star: np.ndarray) -> None:
    res_tol, x_tol = tolerances(solver)
    sol = solver.solve(problem)
    assert sol.ok, (solver.name, sol.status, sol.message)
    assert sol.message == ""
    assert sol.x.shape == (problem.n,)
    assert sol.primal_residual < res_tol, (solver.name, sol.primal_residual)
    assert np.max(np.abs(sol.x - x_star)) < x_tol, (solver.name, np.abs(sol.x - x_star).max())
    f_star = problem.objective(x_star)
    assert abs(sol.objective - f_star) < x_tol * (1.0 + abs(f_star))
    assert sol.solve_time > 0.0


def test_the_dedicated_backends_are_available() -> None:
    for required in ("quadprog", "proxsuite", "daqp"):
        assert required in AVAILABLE
    assert len(AVAILABLE) == len(set(AVAILABLE))


CASES = {
    "full": dict(),
    "no_equalities": dict(n_eq=0),
    "no_inequalities": dict(n_in=0),
    "no_bounds": dict(bounds="none"),
    "lower_bounds_only": dict(bounds="lb"),
    "upper_bounds_only": dict(bounds="ub"),
    "equalities_only": dict(n_in=0, bounds="none"),
    "unconstrained": dict(n_eq=0, n_in=0, bounds="none"),
    "many_active": dict(n=24, n_eq=6, n_in=30, n_active_in=(6, 6), n_active_bounds=(3, 3)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_known_solution(name: str, case: str) -> None:
    solver = get_solver(name)
    for seed in range(3):
        problem, x_star = known_qp(seed, **CASES[case])
        solver.reset()
        check_solution(solver, problem, x_star)


def test_agrees_with_quadprog_on_a_larger_random_qp(name: str) -> None:
    problem, x_star = known_qp(11, n=40, n_eq=10, n_in=50, n_active_in=(8, 8))
    ref = get_solver("quadprog").solve(problem)
    sol = get_solver(name).solve(problem)
    res_tol, x_tol = tolerances(get_solver(name))
    assert ref.ok and sol.ok, sol.message
    assert np.max(np.abs(ref.x - x_star)) < 1e-8
    assert np.max(np.abs(sol.x - ref.x)) < x_tol
    assert sol.primal_residual < res_tol
    assert abs(sol.objective - ref.objective) < x_tol * (1.0 + abs(ref.objective))


@pytest.mark.parametrize("scale", [1e-3, 1e4])
def test_badly_scaled_data(name: str, scale: float) -> None:
    """Scaling every row leaves x* unchanged; the solver must still converge (no tolerance
    below the rounding floor of large data, none meaningless on small data)."""
    if name == "proxqp" and scale < 1.0:
        pytest.skip("qpsolvers' ProxQP call cannot set eps_primal_inf (documented)")
    problem, x_star = known_qp(12)
    for field in ("H", "g", "A", "b", "C", "l", "u"):
        getattr(problem, field)[...] *= scale
    sol = get_solver(name).solve(problem)
    res_tol, x_tol = tolerances(get_solver(name))
    assert sol.ok, sol.message
    assert sol.primal_residual < res_tol * max(1.0, scale)
    assert np.max(np.abs(sol.x - x_star)) < x_tol * max(1.0, 1.0 / scale)


def test_dimensions_change_between_calls(name: str) -> None:
    solver = get_solver(name)
    shapes = [
        dict(n=10, n_eq=3, n_in=8),
        dict(n=14, n_eq=0, n_in=12, bounds="lb"),
        dict(n=14, n_eq=4, n_in=0, bounds="none"),
        dict(n=10, n_eq=3, n_in=8),
        dict(n=10, n_eq=3, n_in=8, bounds="ub"),
        dict(n=6, n_eq=0, n_in=0, bounds="none"),
    ]
    for seed, shape in enumerate(shapes):
        problem, x_star = known_qp(100 + seed, **shape)
        check_solution(solver, problem, x_star)


def test_pattern_of_infinite_sides_changes_between_calls(name: str) -> None:
    solver = get_solver(name)
    problem, x_star = known_qp(5)
    check_solution(solver, problem, x_star)
    # Same dimensions, other rows one-sided: the stacked layouts must be rebuilt.
    for seed in (6, 7):
        other, x_other = known_qp(seed)
        check_solution(solver, other, x_other)


def test_warm_start_gives_the_same_answers_as_cold(name: str) -> None:
    """A sequence of nearby problems, mutated in place as a controller does it."""
    warm = get_solver(name)
    cold = get_solver(name, warm_start=False)
    problem, _ = known_qp(21)
    rng = np.random.default_rng(0)
    H0, g0, C0, l0, u0 = (problem.H.copy(), problem.g.copy(), problem.C.copy(),
                          problem.l.copy(), problem.u.copy())
    res_tol, x_tol = tolerances(warm)
    for k in range(6):
        if k % 2:  # every other step: new matrices (refactorization), else vectors only
            problem.H[:] = H0 + 0.01 * k * np.eye(problem.n)
            problem.C[:] = C0 + 0.01 * rng.standard_normal(C0.shape)
        problem.g[:] = g0 + 0.05 * rng.standard_normal(problem.n)
        shift = 0.02 * rng.standard_normal(problem.n_in)
        problem.l[:] = l0 + shift
        problem.u[:] = u0 + shift
        a, b = warm.solve(problem), cold.solve(problem)
        fresh = get_solver(name).solve(problem)
        assert a.ok and b.ok and fresh.ok, (a.message, b.message)
        assert np.max(np.abs(a.x - fresh.x)) < x_tol
        assert np.max(np.abs(b.x - fresh.x)) < x_tol
        assert a.primal_residual < res_tol


def test_warm_start_is_used(name: str) -> None:
    solver = get_solver(name)
    problem, x_star = known_qp(3, n=30, n_eq=6, n_in=30, n_active_in=(6, 6))
    first = solver.solve(problem)
    second = solver.solve(problem)
    assert first.ok and second.ok
    assert np.max(np.abs(second.x - x_star)) < tolerances(solver)[1]
    if name in WARM:
        assert second.iterations < first.iterations, (first.iterations, second.iterations)


def test_in_place_changes_of_the_matrices_are_seen(name: str) -> None:
    """Adapters cache the matrices to skip unchanged ones: a change must not be missed."""
    solver = get_solver(name)
    problem, _ = known_qp(8)
    solver.solve(problem)
    other, x_other = known_qp(9)  # same dimensions
    for field in ("H", "g", "A", "b", "C", "l", "u", "lb", "ub"):
        getattr(problem, field)[...] = getattr(other, field)
        solver.solve(problem)  # partly changed problems along the way
    check_solution(solver, problem, x_other)


def test_read_only_and_fortran_ordered_data(name: str) -> None:
    """The problem's owner may hand out read-only views; solvers only read them."""
    problem, x_star = known_qp(0)
    problem.H = np.asfortranarray(problem.H)
    problem.C = np.asfortranarray(problem.C)
    for field in ("H", "g", "A", "b", "C", "l", "u", "lb", "ub"):
        getattr(problem, field).flags.writeable = False
    check_solution(get_solver(name), problem, x_star)


INFEASIBLE = {
    "contradictory_rows": QPProblem(
        H=np.eye(2), g=np.zeros(2),
        C=np.array([[1.0, 0.0], [1.0, 0.0]]), l=np.array([-np.inf, 1.0]),
        u=np.array([-1.0, np.inf]),
    ),
    "row_against_bound": QPProblem(
        H=np.eye(2), g=np.zeros(2), C=np.array([[1.0, 1.0]]), l=np.array([3.0]),
        u=np.array([np.inf]), lb=np.zeros(2), ub=np.ones(2),
    ),
    "inconsistent_equalities": QPProblem(
        H=np.eye(3), g=np.ones(3), A=np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0]]),
        b=np.array([0.0, 1.0]),
    ),
    "l_above_u": QPProblem(
        H=np.eye(2), g=np.zeros(2), C=np.eye(2), l=np.array([0.0, 2.0]), u=np.array([1.0, 1.0]),
    ),
    "lb_above_ub": QPProblem(
        H=np.eye(2), g=np.zeros(2), lb=np.array([1.0, 1.0]), ub=np.array([0.0, 2.0]),
    ),
    "lower_side_plus_inf": QPProblem(
        H=np.eye(2), g=np.zeros(2), C=np.eye(2), l=np.array([0.0, np.inf]),
        u=np.array([1.0, np.inf]),
    ),
}


@pytest.mark.parametrize("case", sorted(INFEASIBLE))
def test_infeasible_problem_is_reported_not_raised(name: str, case: str) -> None:
    solver = get_solver(name)
    sol = solver.solve(INFEASIBLE[case])
    assert not sol.ok
    assert sol.status in (SolveStatus.INFEASIBLE, SolveStatus.MAX_ITER, SolveStatus.FAILED)
    assert np.isnan(sol.x).all() and sol.x.shape == (INFEASIBLE[case].n,)
    assert sol.primal_residual == np.inf and np.isnan(sol.objective)
    assert sol.message
    # The screened cases say INFEASIBLE whatever the backend.
    if case in ("l_above_u", "lb_above_ub", "lower_side_plus_inf"):
        assert sol.status is SolveStatus.INFEASIBLE


def test_infeasible_rows_without_screening(name: str) -> None:
    solver = get_solver(name, check_inputs=False)
    for case in ("contradictory_rows", "inconsistent_equalities", "row_against_bound"):
        sol = solver.solve(INFEASIBLE[case])
        assert not sol.ok and np.isnan(sol.x).all() and sol.message


def test_recovers_after_a_failure(name: str) -> None:
    solver = get_solver(name)
    problem, x_star = known_qp(4)
    check_solution(solver, problem, x_star)
    assert not solver.solve(INFEASIBLE["contradictory_rows"]).ok
    check_solution(solver, problem, x_star)
    bad = known_qp(4)[0]
    bad.H[0, 0] = np.nan
    assert not solver.solve(bad).ok
    check_solution(solver, problem, x_star)


@pytest.mark.parametrize("field", ["H", "g", "A", "b", "C", "l", "u", "lb", "ub"])
def test_nan_in_data_fails_cleanly(name: str, field: str) -> None:
    problem, _ = known_qp(2)
    getattr(problem, field)[1] = np.nan  # a whole row for matrices
    sol = get_solver(name).solve(problem)
    assert sol.status is SolveStatus.FAILED
    assert np.isnan(sol.x).all()
    assert f"{field} has a" in sol.message
    assert "NaN" in sol.message or "non-finite" in sol.message


def test_inf_in_H_fails_cleanly(name: str) -> None:
    problem, _ = known_qp(2)
    problem.H[3, 3] = np.inf
    sol = get_solver(name).solve(problem)
    assert sol.status is SolveStatus.FAILED and np.isnan(sol.x).all()


def test_nan_in_H_without_screening_does_not_raise(name: str) -> None:
    problem, _ = known_qp(2, n=8, n_eq=2, n_in=6)
    problem.H[0, 0] = np.nan
    sol = get_solver(name, check_inputs=False, max_iter=50).solve(problem)
    assert not sol.ok and np.isnan(sol.x).all() and sol.message


def test_semidefinite_hessian(name: str) -> None:
    """H = 0 on a box: quadprog refuses it (documented), the others solve the LP-like QP."""
    problem = QPProblem(
        H=np.diag([1.0, 0.0]), g=np.array([1.0, -1.0]), lb=-np.ones(2), ub=np.ones(2)
    )
    sol = get_solver(name).solve(problem)
    if "quadprog" in name:
        assert sol.status is SolveStatus.FAILED
        assert "positive definite" in sol.message
    else:
        assert sol.ok, sol.message
        assert np.max(np.abs(sol.x - [-1.0, 1.0])) < 1e-5


def test_solve_time_is_the_backend_call(name: str) -> None:
    solver = get_solver(name)
    problem, _ = known_qp(1)
    start = time.perf_counter()
    sol = solver.solve(problem)
    total = time.perf_counter() - start
    assert 0.0 < sol.solve_time <= total


def test_iterations_reported(name: str) -> None:
    sol = get_solver(name).solve(known_qp(1)[0])
    if name in ("quadprog", "proxsuite", "daqp"):
        assert sol.iterations >= 1


# ---------------------------------------------------------------- registry and options


def test_unknown_name_raises_with_suggestions() -> None:
    with pytest.raises(UnknownSolverError) as info:
        get_solver("quadprg")
    err = info.value
    assert isinstance(err, KeyError) and isinstance(err, OcraError)
    assert err.name == "quadprg"
    assert "quadprog" in err.suggestions
    assert "quadprog" in str(err)


def test_unknown_generic_name_raises() -> None:
    with pytest.raises(UnknownSolverError) as info:
        get_solver("qpsolvers:quadprogg")
    assert "qpsolvers:quadprog" in info.value.suggestions
    with pytest.raises(UnknownSolverError):
        get_solver("no-such-solver")
    with pytest.raises(UnknownSolverError):
        get_solver(42)  # type: ignore[arg-type]


def test_generic_path_for_a_dedicated_backend() -> None:
    solver = get_solver("qpsolvers:quadprog")
    assert solver.name == "qpsolvers:quadprog"
    assert type(solver).__name__ == "QpsolversSolver"
    problem, x_star = known_qp(0)
    check_solution(solver, problem, x_star)
    # The name round-trips.
    assert get_solver(solver.name).name == solver.name


def test_names_are_case_insensitive() -> None:
    assert get_solver("QuadProg").name == "quadprog"
    assert get_solver(" DAQP ").name == "daqp"


def test_dedicated_adapters_for_the_dedicated_names() -> None:
    for key, cls in (("quadprog", "QuadprogSolver"), ("proxsuite", "ProxsuiteSolver"),
                     ("daqp", "DaqpSolver")):
        solver = get_solver(key)
        assert type(solver).__name__ == cls and solver.name == key


def test_options() -> None:
    s = get_solver("proxsuite", eps_abs=1e-7, max_iter=50, check_duality_gap=True)
    assert s.eps_abs == 1e-7 and s.max_iter == 50
    assert "eps_abs=1e-07" in repr(s)
    assert get_solver("daqp", dual_tol=1e-10).solve(known_qp(0)[0]).ok
    with pytest.raises(InvalidValueError, match="no_such_setting"):
        get_solver("daqp", no_such_setting=1)
    with pytest.raises(InvalidValueError):
        get_solver("proxsuite", nope=1)
    with pytest.raises(InvalidValueError):
        get_solver("quadprog", tolerance=1e-3)
    with pytest.raises(InvalidValueError):
        get_solver("proxsuite", eps_abs=-1.0)
    with pytest.raises(InvalidValueError):
        get_solver("daqp", max_iter=0)
    # The common options are accepted by every backend, even where they do not apply.
    for key in SOLVERS:
        get_solver(key, eps_abs=1e-8, max_iter=100, warm_start=False)


def test_bad_backend_setting_in_generic_path_fails_cleanly() -> None:
    """qpsolvers hands unknown keywords to the backend, which raises at solve time."""
    solver = get_solver("qpsolvers:daqp", not_a_daqp_setting=1.0)
    sol = solver.solve(known_qp(0)[0])
    assert sol.status is SolveStatus.FAILED and np.isnan(sol.x).all()
    assert "not_a_daqp_setting" in sol.message


def test_max_iter_status() -> None:
    problem, _ = known_qp(3, n=30, n_eq=6, n_in=30, n_active_in=(6, 6))
    sol = get_solver("proxsuite", max_iter=1).solve(problem)
    assert sol.status is SolveStatus.MAX_ITER and np.isnan(sol.x).all()
    sol = get_solver("daqp", max_iter=2).solve(problem)
    assert sol.status is SolveStatus.MAX_ITER and np.isnan(sol.x).all()
