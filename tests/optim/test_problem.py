"""QPProblem.relative_violation: each row's violation over the magnitude of its terms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocra_optim import QPProblem


def _problem():
    return QPProblem(
        H=np.eye(3), g=np.zeros(3),
        A=np.array([[300.0, -300.0, 0.0]]), b=np.array([0.0]),
        C=np.array([[1.0, 0.0, 1.0]]), l=np.array([-np.inf]), u=np.array([1.0]),
        lb=np.array([-np.inf, -np.inf, -2.0]), ub=np.array([5.0, np.inf, np.inf]),
    )


def test_a_feasible_point_has_no_violation():
    assert _problem().relative_violation(np.array([1.0, 1.0, 0.0])) == 0.0


def test_rows_are_relative_to_their_terms():
    p = _problem()
    # 300 * 1 - 300 * (1 - 1e-9) = 3e-7 over 1 + 300 + 300: relative 5e-10
    v = p.relative_violation(np.array([1.0, 1.0 - 1e-9, 0.0]))
    assert v == pytest.approx(3e-7 / 601.0, rel=1e-6)
    # an inequality 0.5 above its side, terms 1 + 0.5: relative 0.5 / 2.5
    assert p.relative_violation(np.array([1.0, 1.0, 0.5])) == pytest.approx(0.5 / 2.5)
    # x0 1 above its bound 5 (relative 1 / 7), x2 3 below its bound -2 (3 / 6): the worst
    assert p.relative_violation(np.array([6.0, 6.0, -5.0])) == pytest.approx(3.0 / 6.0)


def test_it_agrees_with_the_absolute_residual_on_small_rows():
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = 6
        C = rng.normal(size=(4, n)) * 1e-3
        p = QPProblem(H=np.eye(n), g=np.zeros(n), A=rng.normal(size=(2, n)) * 1e-3,
                      b=rng.normal(size=2) * 1e-3, C=C, l=np.full(4, -1e-3), u=np.full(4, 1e-3))
        x = rng.normal(size=n)
        assert p.relative_violation(x) == pytest.approx(p.primal_residual(x), rel=2e-2, abs=1e-18)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_point_never_passes(bad):
    x = np.array([1.0, 1.0, 0.0])
    x[1] = bad
    assert _problem().relative_violation(x) == math.inf


def test_nan_data_never_pass():
    p = _problem()
    p.u[0] = np.nan
    assert p.relative_violation(np.array([1.0, 1.0, 0.0])) == math.inf
