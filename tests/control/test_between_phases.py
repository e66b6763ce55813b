"""The controller's ``between_phases`` hook: called inside every cycle, between the
computation's phases, and never able to change or stop the cycle."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_control import HocraController, HybridController, WocraController
from ocra_icub import load_model

from .helpers import icub_standing, perturb_targets


@pytest.mark.parametrize("cls", [WocraController, HocraController, HybridController])
def test_the_hook_runs_between_the_phases_and_changes_nothing(cls):
    model = load_model()
    model.update(model.home, np.zeros(model.nv))
    ctrl = icub_standing(model, controller=cls, solver="daqp")
    twin = icub_standing(model, controller=cls, solver="daqp")
    rng = np.random.default_rng(3)
    perturb_targets(ctrl, model, rng)
    for name in ("com", "r_hand", "l_hand"):
        twin.get_task(name).set_desired(ctrl.get_task(name).desired_position)
    calls = []

    def hook():
        calls.append(ctrl.model is model)
        raise RuntimeError("a hook that fails")  # dropped: the cycle goes on

    ctrl.between_phases = hook
    for k in range(5):
        mine, theirs = ctrl.compute(), twin.compute()
        assert mine.ok and theirs.ok, (mine.message, theirs.message)
        assert len(calls) == 2 * (k + 1)  # after the task updates, after the assembly
        np.testing.assert_allclose(mine.tau, theirs.tau, rtol=1e-9,
                                   atol=1e-9 * np.abs(theirs.tau).max())
