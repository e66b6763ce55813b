"""Closed loops integrated with the QP's own accelerations (dt = 1 ms)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ocra_control import FullPostureTask, MinimumJerkTrajectory, PositionTask, WocraController


def _step(model, ctrl, q, v, dt):
    model.update(q, v)
    result = ctrl.compute()
    assert result.ok, result.message
    v = v + result.dv * dt
    return pin.integrate(model.model, q, v * dt), v, result


@pytest.mark.slow
def test_panda_follows_a_minimum_jerk_path(panda):
    dt = 1e-3
    q, v = panda.home.copy(), np.zeros(panda.nv)
    panda.update(q, v)
    ctrl = WocraController(panda, solver="daqp", dt=dt)
    tcp = ctrl.add_task(PositionTask("tcp", "panda_hand_tcp", kp=400.0, weight=10.0))
    ctrl.add_task(FullPostureTask("posture", kp=10.0, weight=0.01))
    start = panda.position("panda_hand_tcp")
    waypoints = np.array([start, start + [0.1, 0.1, 0.0], start + [0.1, 0.1, -0.1]])
    path = MinimumJerkTrajectory(waypoints, durations=[1.0, 1.0])
    worst = 0.0
    steps = round((path.duration + 0.5) / dt)
    for k in range(steps):
        sample = path.sample(k * dt)
        tcp.set_desired(sample.position, sample.velocity, sample.acceleration)
        q, v, result = _step(panda, ctrl, q, v, dt)
        worst = max(worst, float(np.max(np.abs(result.tau) / panda.tau_max)))
        if k * dt <= path.duration:
            tracking = np.linalg.norm(panda.position("panda_hand_tcp") - sample.position)
            assert tracking < 5e-3  # the whole way
    final = np.linalg.norm(panda.position("panda_hand_tcp") - waypoints[-1])
    print(f"Panda min-jerk: final error {1e3 * final:.3f} mm, max |tau|/tau_max {worst:.2f}")
    assert final < 1e-3
    assert worst <= 1.0


def test_panda_short_reach_converges(panda):
    """A fast check of the same loop: 0.6 s towards a point 5 cm away."""
    dt = 1e-3
    q, v = panda.home.copy(), np.zeros(panda.nv)
    panda.update(q, v)
    ctrl = WocraController(panda, dt=dt)
    tcp = ctrl.add_task(PositionTask("tcp", "panda_hand_tcp", kp=400.0, weight=10.0))
    ctrl.add_task(FullPostureTask("posture", kp=10.0, weight=0.01))
    target = panda.position("panda_hand_tcp") + [0.0, 0.05, 0.0]
    tcp.set_desired(target)
    errors = []
    for _ in range(600):
        q, v, _ = _step(panda, ctrl, q, v, dt)
        errors.append(np.linalg.norm(panda.position("panda_hand_tcp") - target))
    assert errors[-1] < 1e-3
    assert errors[-1] < errors[100] < errors[0]
