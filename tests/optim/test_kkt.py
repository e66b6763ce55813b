"""The compiled KKT kernels against dense linear algebra."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_optim.solvers import kkt

_NONE = np.zeros(0)


def _random(seed: int, n: int, k: int):
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((n + 5, n))
    H = B.T @ B + 1e-3 * np.eye(n)
    return H, rng.standard_normal(n), rng.standard_normal((k, n)), rng.standard_normal(k)


def _outputs(n: int, m: int):
    return (np.zeros(m), np.zeros(m, dtype=np.intp), np.zeros(m), np.zeros(n, dtype=np.intp),
            np.zeros(n), np.zeros(m, dtype=np.intp))


def _solve(H, g, A, b, C=None, l=None, u=None, lb=_NONE, ub=_NONE, rows=(), sides=(),
           bounds=(), bound_sides=(), tol=1e-9):
    n = H.shape[0]
    C = np.zeros((0, n)) if C is None else C
    l = np.zeros(0) if l is None else l
    u = np.zeros(0) if u is None else u
    x = np.empty(n)
    out = _outputs(n, C.shape[0])
    res = kkt.solve_on_active_set(
        H, g, A, b, C, l, u, lb, ub, np.asarray(rows, dtype=np.intp), np.asarray(sides, float),
        np.asarray(bounds, dtype=np.intp), np.asarray(bound_sides, float),
        tol, 1e-9, 1e-8, 1e-3, np.zeros((n, n)), x, *out)
    return res, x, out


@pytest.mark.parametrize(("n", "k"), [(10, 0), (10, 3), (56, 12), (30, 29)])
def test_equality_qp_matches_the_kkt_system(n: int, k: int) -> None:
    H, g, A, b = _random(n + k, n, k)
    (code, residual, objective, *_), x, _ = _solve(H, g, A, b)
    assert code == kkt.OK
    K = np.block([[H, A.T], [A, np.zeros((k, k))]])
    ref = np.linalg.solve(K, np.concatenate((-g, b)))
    np.testing.assert_allclose(x, ref[:n], rtol=1e-9, atol=1e-10)
    assert residual == pytest.approx(np.abs(A @ x - b).max() if k else 0.0, abs=1e-12)
    assert objective == pytest.approx(0.5 * x @ H @ x + g @ x, rel=1e-9, abs=1e-12)


def test_active_rows_and_bounds_are_held_at_their_sides() -> None:
    """min 0.5 |x - c|^2 with x_0 + x_1 <= 1 and x_2 >= 0.5 active: a known optimum."""
    H = np.eye(3)
    c = np.array([1.0, 1.0, 0.0])
    C = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    l, u = np.array([-np.inf, -10.0]), np.array([1.0, 10.0])
    lb, ub = np.full(3, -5.0), np.full(3, 5.0)
    lb[2] = 0.5
    (code, _, _, n_act, n_bact, *_), x, out = _solve(
        H, -c, np.zeros((0, 3)), np.zeros(0), C, l, u, lb, ub, rows=[0], sides=[1.0],
        bounds=[2], bound_sides=[-1.0])
    assert code == kkt.OK
    np.testing.assert_allclose(x, [0.5, 0.5, 0.5], atol=1e-12)
    _, rows, row_side, bounds, bound_side, _ = out
    assert (n_act, n_bact) == (1, 1)
    assert rows[0] == 0 and row_side[0] == 1.0 and bounds[0] == 2 and bound_side[0] == -1.0


@pytest.mark.parametrize(("case", "code"), [
    ("wrong_sign", kkt.WRONG_SIGN), ("violated", kkt.VIOLATED),
    ("dependent", kkt.DEPENDENT_ROWS), ("indefinite", kkt.NOT_POSITIVE_DEFINITE),
    ("infinite", kkt.INFINITE_SIDE), ("nan", kkt.VIOLATED),
])
def test_a_wrong_prediction_says_why(case: str, code: int) -> None:
    H = np.eye(2)
    g = np.array([-0.5, 0.0])  # unconstrained optimum (0.5, 0)
    C = np.array([[1.0, 0.0], [1.0, 0.0]])
    l, u = np.array([-np.inf, -np.inf]), np.array([1.0, 1.0])
    rows, sides = [0], [1.0]
    if case == "violated":
        g = np.array([-2.0, 0.0])  # x_0 = 2 > 1 with nothing predicted
        rows, sides = [], []
    elif case == "dependent":
        g = np.array([-2.0, 0.0])
        rows, sides = [0, 1], [1.0, 1.0]
    elif case == "indefinite":
        H = np.diag([1.0, -1.0])
    elif case == "infinite":
        sides = [-1.0]  # held at l = -inf
    elif case == "nan":
        C = C.copy()
        C[1, 1] = np.nan
        rows, sides = [], []
    (got, *_), _, _ = _solve(H, g, np.zeros((0, 2)), np.zeros(0), C, l, u, rows=rows,
                             sides=sides)
    assert got == code


def test_check_solution_reports_slacks_and_residuals() -> None:
    rng = np.random.default_rng(3)
    n, m = 7, 9
    C = rng.standard_normal((m, n))
    x = rng.standard_normal(n)
    cx = C @ x
    l, u = cx - rng.uniform(0, 1, m), cx + rng.uniform(0, 1, m)
    l[2] = cx[2]  # active at its lower side
    u[5] = cx[5] + 1e-12  # active at its upper side
    lb, ub = x - 1.0, x + 2.0
    A = rng.standard_normal((3, n))
    b = A @ x + np.array([0.0, 1e-3, 0.0])
    slack, rows, row_side, bounds, bound_side, near = _outputs(n, m)
    worst, worst_b, residual, n_act, n_bact, n_near = kkt.check_solution(
        C, l, u, lb, ub, A, b, x, 1e-8, 0.1, slack, rows, row_side, bounds, bound_side, near)
    np.testing.assert_allclose(slack, np.minimum(cx - l, u - cx), atol=1e-12)
    assert worst == pytest.approx(slack.min(), abs=1e-15)
    assert worst_b == pytest.approx(1.0)
    assert residual == pytest.approx(1e-3, rel=1e-9)
    assert sorted(rows[:n_act]) == [2, 5] and n_bact == 0
    assert dict(zip(rows[:n_act], row_side[:n_act], strict=True)) == {2: -1.0, 5: 1.0}
    assert set(near[:n_near]) == set(np.nonzero(slack < 0.1)[0])


def test_a_dependent_held_row_is_named() -> None:
    """Row 2 of C is row 0 plus row 1: the Cholesky of G H^-1 G^T stops at its pivot, and
    the kernel names it (its position among the held rows) for the predictor to drop; an
    equality that depends on the other equalities is not named (-1)."""
    H = np.eye(3)
    g = np.array([-1.0, -1.0, -1.0])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    l, u = np.full(3, -np.inf), np.array([0.5, 0.5, 1.0])
    (code, *_, culprit, _side), _, _ = _solve(H, g, np.zeros((0, 3)), np.zeros(0), C, l, u,
                                              rows=[0, 1, 2], sides=[1.0, 1.0, 1.0])
    assert code == kkt.DEPENDENT_ROWS and culprit == 2
    A = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    (code, *_, culprit, _side), _, _ = _solve(H, g, A, np.array([0.5, 1.0]))
    assert code == kkt.DEPENDENT_ROWS and culprit == -1


@pytest.mark.parametrize("n", [1, 7, 56])
def test_cholesky_and_the_multi_column_solve_match_numpy(n: int) -> None:
    rng = np.random.default_rng(n)
    B = rng.standard_normal((n + 3, n))
    H = B.T @ B + 1e-3 * np.eye(n)
    L = np.zeros((n, n))
    assert kkt._cholesky(H, L) == -1
    ref = np.linalg.cholesky(H)
    np.testing.assert_allclose(np.tril(L), ref, rtol=1e-10, atol=1e-12)
    Y = rng.standard_normal((n, 5))
    want = np.linalg.solve(ref, Y)
    kkt._forward_columns(L, Y)
    np.testing.assert_allclose(Y, want, rtol=1e-9, atol=1e-10)
    H[n // 2, n // 2] = -1.0
    assert kkt._cholesky(H, L) >= 0
