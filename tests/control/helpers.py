"""Problem builders shared by the controller tests."""

from __future__ import annotations

import numpy as np

from ocra_control import WocraController
from ocra_icub.demo import build_standing_controller


def icub_standing(model, *, mu: float = 0.3, controller=WocraController, **kwargs):
    """The iCub standing problem: 2 feet x 4 corners, CoM, posture, torso, both hands,
    every task at level 0, no minimum normal force (the problem these tests were written on)."""
    kwargs.setdefault("min_normal_force", 0.0)
    return build_standing_controller(model, controller, levels=None, mu=mu, **kwargs)


def perturb_targets(ctrl, model, rng: np.random.Generator) -> None:
    """Random targets near the current state so that every task is active."""
    model.update(model.q, model.v)
    ctrl.get_task("com").set_desired(model.com + rng.normal(scale=0.01, size=3))
    for hand in ("r_hand", "l_hand"):
        ctrl.get_task(hand).set_desired(model.position(hand) + rng.normal(scale=0.05, size=3))


def friction_violation(result, ctrl) -> float:
    """Largest violation of the true cone |f_t| <= mu f_n over all active contact points."""
    worst = 0.0
    for contact in ctrl.contacts():
        if not contact.active:
            continue
        f = result.contact_forces[contact.name]
        n = contact.normal()
        fn = f @ n
        ft = np.linalg.norm(f - np.outer(fn, n), axis=1)
        worst = max(worst, float(np.max(ft - contact.mu * fn)))
        worst = max(worst, float(np.max(contact.min_normal_force - fn)))
    return worst


def largest_torque_difference(model, fast, slow, cycles: int, dt: float = 1e-3) -> float:
    """Drive two controllers of the same tasks with the same states (the second one's
    accelerations integrated) for ``cycles`` cycles: the right hand 10 cm away, the CoM
    swaying 3 cm at 0.5 Hz. Returns the largest torque difference between them [Nm]."""
    import math

    import pinocchio as pin

    q, v = model.home.copy(), np.zeros(model.nv)
    model.update(q, v)
    goal = model.position("r_hand") + np.array([0.06, -0.04, 0.06])
    for ctrl in (fast, slow):
        ctrl.get_task("r_hand").set_desired(goal)
    com0 = model.com.copy()
    worst = 0.0
    for k in range(cycles):
        target = com0 + [0.0, 0.03 * math.sin(math.pi * k * dt), 0.0]
        for ctrl in (fast, slow):
            ctrl.get_task("com").set_desired(target)
        model.update(q, v)
        a, b = fast.compute(), slow.compute()
        assert a.ok and b.ok, (a.message, b.message)
        worst = max(worst, float(np.abs(a.tau - b.tau).max()))
        v = v + b.dv * dt
        q = pin.integrate(model.model, q, v * dt)
    return worst
