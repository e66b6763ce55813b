"""Every backend call is bounded, and the cycle budget stops retries (issue 8, item 5)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from ocra_control import HocraController, WocraController
from ocra_optim import get_solver
from ocra_utils import InvalidValueError

from .helpers import assert_hard_constraints, icub_standing, perturb_targets


def _far_stiff_hand(icub, **kwargs):
    """A hand task of weight 1e6 and kp 1e6 with its target 1 m away: ProxQP with its own
    iteration limits made 1.5 million inner iterations on this cycle (28.7 s)."""
    icub.update(icub.home, np.zeros(icub.nv))
    ctrl = icub_standing(icub, formulation="full", **kwargs)
    hand = ctrl.get_task("r_hand")
    hand.weight = 1e6
    hand.kp = 1e6
    hand.set_desired(icub.position("r_hand") + np.array([1.0, 0.0, 0.0]))
    return ctrl


def test_proxsuite_inner_and_outer_iterations_are_bounded(icub):
    solver = get_solver("proxsuite")
    assert solver.max_iter == 200 and solver.settings.get("max_iter_in", 20) == 20
    ctrl = _far_stiff_hand(icub, solver="proxsuite")
    start = time.perf_counter()
    result = ctrl.compute()
    elapsed = time.perf_counter() - start
    assert elapsed < 5.0  # 0.3 s on a loaded 2-core machine; 28.7 s before the bound
    assert_hard_constraints(result, ctrl)


def test_a_spent_cycle_budget_gives_the_fallback_instead_of_a_retry(icub):
    ctrl = _far_stiff_hand(icub, solver="proxsuite", cycle_budget=1e-6)
    result = ctrl.compute()
    assert not result.ok
    assert "cycle budget" in result.message and "MAX_ITER" in result.message
    assert np.all(np.abs(result.tau) <= icub.tau_max)


def test_the_budget_leaves_good_cycles_alone(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    ctrl = icub_standing(icub, controller=HocraController, solver="quadprog",
                         cycle_budget=1e-6)
    perturb_targets(ctrl, icub, np.random.default_rng(0))
    assert all(ctrl.compute().ok for _ in range(5))


@pytest.mark.parametrize("controller", [WocraController, HocraController])
def test_daqp_gets_the_budget_as_its_time_limit(icub, controller):
    icub.update(icub.home, np.zeros(icub.nv))
    ctrl = icub_standing(icub, controller=controller, solver="daqp", cycle_budget=0.5)
    assert ctrl.solver.settings["time_limit"] == 0.5
    assert ctrl.compute().ok
    ctrl.cycle_budget = None
    assert "time_limit" not in ctrl.solver.settings
    assert ctrl.compute().ok


def test_a_long_daqp_solve_stops_at_the_budget(icub):
    """DAQP cycles for 0.05-0.1 s on the stiff far-away hand; with a 0.1 ms budget it stops
    at its time limit and the cycle falls back at once."""
    icub.update(icub.home, np.zeros(icub.nv))
    icub_standing(icub, solver="daqp", formulation="full").compute()  # kernels loaded
    ctrl = _far_stiff_hand(icub, solver="daqp", cycle_budget=1e-4)
    start = time.perf_counter()
    result = ctrl.compute()
    assert time.perf_counter() - start < 0.04
    assert not result.ok and "time limit" in result.message and "cycle budget" in result.message


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), "1"])
def test_the_cycle_budget_is_validated(icub, value):
    with pytest.raises(InvalidValueError, match="cycle_budget"):
        WocraController(icub, cycle_budget=value)
