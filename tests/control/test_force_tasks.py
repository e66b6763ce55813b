"""Force and torque tasks inside the weighted controller."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_control import ContactForceTask, TorqueTask
from ocra_utils import InvalidValueError, UnknownTaskError

from .helpers import icub_standing


def test_contact_force_task_shifts_the_load(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    ctrl = icub_standing(icub)
    left = ctrl.get_task("l_sole")
    weight = icub.mass * 9.81
    task = ctrl.add_task(ContactForceTask("l_load", left, components="fz", weight=1.0))
    task.set_desired([0.0, 0.0, 0.7 * weight, 0.0, 0.0, 0.0])
    result = ctrl.compute()
    assert result.ok
    fz_left = result.contact_forces["l_sole"][:, 2].sum()
    fz_right = result.contact_forces["r_sole"][:, 2].sum()
    assert fz_left == pytest.approx(0.7 * weight, rel=0.02)
    assert fz_left + fz_right == pytest.approx(weight, rel=0.01)
    np.testing.assert_allclose(left.wrench(result.contact_forces["l_sole"])[2], fz_left)


def test_contact_force_task_pi_servo(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    ctrl = icub_standing(icub)
    left = ctrl.get_task("l_sole")
    task = ctrl.add_task(ContactForceTask("l_load", left, components="fz", kp=0.5, ki=10.0,
                                          weight=1.0))
    task.set_desired([0, 0, 150.0, 0, 0, 0])
    task.set_measured([0, 0, 140.0, 0, 0, 0])  # the sensor reads 10 N short
    ctrl.compute()
    # w* = w_ref + kp (w_ref - w_meas) + ki * integral = 150 + 5 + 10 * 10 * dt
    assert task.r[0] == pytest.approx(150.0 + 5.0 + 10.0 * 10.0 * ctrl.dt)


def test_force_task_needs_its_contact(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    ctrl = icub_standing(icub)
    left = ctrl.get_task("l_sole")
    ctrl.remove_task("l_sole")
    with pytest.raises(UnknownTaskError):
        ctrl.add_task(ContactForceTask("l_load", left))
    with pytest.raises(InvalidValueError, match="components"):
        ContactForceTask("bad", left, components="fq")


def test_removing_a_contact_removes_its_force_tasks(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    ctrl = icub_standing(icub)
    ctrl.add_task(ContactForceTask("l_load", ctrl.get_task("l_sole")))
    ctrl.remove_task("l_sole")
    assert not ctrl.has_task("l_load")
    assert ctrl.compute().ok


def test_torque_task_minimises_selected_torques(panda):
    panda.update(panda.home, np.zeros(panda.nv))
    from ocra_control import WocraController

    ctrl = WocraController(panda)
    task = ctrl.add_task(TorqueTask("t", joints=["panda_joint1"], weight=10.0))
    task.set_desired(5.0)
    result = ctrl.compute()
    assert result.ok
    assert result.tau[0] == pytest.approx(5.0, abs=1e-3)
