"""Renamed switches, counters and methods keep working, with a DeprecationWarning."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_control import HocraController, WocraController
from ocra_optim import WorkingSetSolver, get_solver
from ocra_optim.prioritization import WeightedStrategy
from ocra_optim.prioritization._predicted import PredictedStages
from ocra_optim.solvers.prediction import ActiveSetPredictor


def test_screen_inequalities_is_working_set(panda):
    with pytest.warns(DeprecationWarning, match="working_set"):
        ctrl = WocraController(panda, screen_inequalities=False)
    assert ctrl.working_set is False and not isinstance(ctrl.solver, WorkingSetSolver)
    with pytest.warns(DeprecationWarning):
        assert ctrl.screen_inequalities is False
    cascade = HocraController(panda, working_set=False)  # one name on every controller
    assert cascade.working_set is False and cascade.strategy.working_set is False


def test_working_set_solver_counters_and_options(panda):
    solver = WorkingSetSolver(get_solver("daqp", eps_abs=1e-10))
    assert solver.eps_abs == 1e-10 and solver.name == "daqp"  # the backend's, read through
    with pytest.warns(DeprecationWarning, match="methods"):
        assert solver.stages is solver.methods
    with pytest.warns(DeprecationWarning, match="method"):
        assert solver.stage == solver.method
    with pytest.raises(AttributeError):
        solver.no_such_option


def test_renamed_methods_and_torque_bounds(panda):
    stages = PredictedStages(1e-9)
    with pytest.warns(DeprecationWarning, match="count_down_pause"):
        assert stages.ready()
    with pytest.warns(DeprecationWarning, match="remember_check"):
        ActiveSetPredictor().accept()
    with pytest.warns(DeprecationWarning, match="torque_range"):
        lo, hi, _ = panda.torque_bounds()
    np.testing.assert_array_equal((lo, hi), panda.torque_range())
    with pytest.warns(DeprecationWarning, match="HierarchicalStrategy"):
        WeightedStrategy()
