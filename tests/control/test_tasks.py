"""Every task's Jacobian and drift against finite differences, gains and errors, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ocra_control import (
    CoMTask,
    FullPostureTask,
    OrientationTask,
    PartialPostureTask,
    PlanarContact,
    PointContact,
    PoseTask,
    PositionTask,
    TorqueTask,
)
from ocra_utils import (
    DuplicateNameError,
    InvalidValueError,
    ShapeError,
    UnknownFrameError,
    UnknownJointError,
)
from tests.conftest import random_state

EPS = 1e-6


def _rotation_of(task):
    return task.current_placement().rotation


def _feature(task):
    """The task's feature as (vector part, rotation part or None) at the model's state."""
    if isinstance(task, (FullPostureTask, PartialPostureTask)):
        return task.model.q[task._qi].copy(), None
    if isinstance(task, CoMTask):
        return task.model.com[task.axes].copy(), None
    if isinstance(task, PositionTask):
        return task.current_position()[task.axes], None
    if isinstance(task, OrientationTask):
        return np.zeros(0), _rotation_of(task)
    if isinstance(task, PoseTask):
        return task.current_placement().translation[task.axes], _rotation_of(task)
    raise AssertionError(task)


def _fd_jacobian_check(task, q, v, rng, feature=_feature):
    """The task's Jacobian and drift against central differences of ``feature(task)``
    (a (vector part, rotation part or None) pair) at a random direction."""
    model = task.model
    dq = rng.normal(size=model.nv)
    model.update(q, v)
    task.update()
    J = task.jacobian
    vals = []
    for s in (1, -1):
        model.update(pin.integrate(model.model, q, s * EPS * dq), v)
        vals.append(feature(task))
    model.update(q, v)
    task.update()
    (pp, Rp), (pm, Rm) = vals
    fd = (pp - pm) / (2 * EPS)
    if Rp is not None:
        fd = np.concatenate([fd, pin.log3(Rp @ Rm.T) / (2 * EPS)])
    np.testing.assert_allclose(J @ dq, fd, atol=2e-6, err_msg=f"Jacobian of {task.name}")
    # drift: d/dt (J v) along q(t) with dv = 0
    rates = []
    for s in (1, -1):
        model.update(pin.integrate(model.model, q, s * EPS * v), v)
        task.update()
        rates.append(task.jacobian @ v)
    model.update(q, v)
    task.update()
    np.testing.assert_allclose(task.drift, (rates[0] - rates[1]) / (2 * EPS), atol=2e-5,
                               err_msg=f"drift of {task.name}")


def _icub_tasks():
    return [
        CoMTask("com"),
        CoMTask("com_xy", axes="xy"),
        FullPostureTask("posture"),
        PartialPostureTask("arm", joints=["r_elbow", "r_shoulder_pitch", "torso_yaw"]),
        PositionTask("hand", "r_hand", offset=[0.05, 0.02, -0.01]),
        PositionTask("hand_z", "r_hand", axes="z"),
        OrientationTask("torso", "chest"),
        PoseTask("foot", "l_sole", offset=pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3),
                                                   np.array([0.02, 0.0, 0.01]))),
        PoseTask("foot_xz", "r_sole", axes="xz"),
    ]


@pytest.mark.parametrize("index", range(len(_icub_tasks())))
def test_icub_task_jacobians_and_drifts(icub, index):
    task = _icub_tasks()[index]
    task.bind(icub)
    rng = np.random.default_rng(index)
    for _ in range(3):
        q, v = random_state(icub, rng)
        _fd_jacobian_check(task, q, v, rng)


@pytest.mark.parametrize("make", [
    lambda: PositionTask("tcp", "panda_hand_tcp", offset=[0, 0, 0.02]),
    lambda: OrientationTask("tcp_R", "panda_hand_tcp"),
    lambda: PoseTask("tcp_pose", "panda_hand_tcp"),
    lambda: FullPostureTask("posture"),
    lambda: CoMTask("com", axes="xz"),
])
def test_panda_task_jacobians_and_drifts(panda, make):
    task = make()
    task.bind(panda)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q, v = random_state(panda, rng)
        _fd_jacobian_check(task, q, v, rng)


def test_contact_point_jacobians_are_point_velocities(icub):
    c = PlanarContact("foot", "l_sole", icub.sole_corners["l_sole"], mu=0.3)
    p = PointContact("toe", "r_sole", offset=[0.1, 0.02, 0.0])
    for contact in (c, p):
        contact.bind(icub)
    rng = np.random.default_rng(3)
    q, v = random_state(icub, rng)

    def points(contact):
        R = icub.rotation(contact.frame)
        if isinstance(contact, PointContact):
            return (icub.position(contact.frame) + R @ contact.offset)[None]
        return icub.position(contact.frame) + contact.points @ R.T

    dq = rng.normal(size=icub.nv)
    for contact in (c, p):
        icub.update(pin.integrate(icub.model, q, EPS * dq), v)
        plus = points(contact)
        icub.update(pin.integrate(icub.model, q, -EPS * dq), v)
        minus = points(contact)
        icub.update(q, v)
        contact.update()
        fd = ((plus - minus) / (2 * EPS)).ravel()
        np.testing.assert_allclose(contact.Jc @ dq, fd, atol=2e-6)


def test_servo_law_and_default_damping(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    task = CoMTask("com", kp=16.0)
    assert task.kd == pytest.approx(8.0)  # 2 sqrt(kp)
    task.bind(icub)
    target = icub.com + np.array([0.01, -0.02, 0.0])
    task.set_desired(target, velocity=[0.1, 0, 0], acceleration=[0, 0, 0.5])
    task.update()
    e = target - icub.com
    de = np.array([0.1, 0, 0]) - icub.com_velocity
    np.testing.assert_allclose(task.error, e)
    np.testing.assert_allclose(task.desired_acceleration(), [0, 0, 0.5] + 16 * e + 8 * de)
    np.testing.assert_allclose(task.r, task.desired_acceleration() - icub.com_drift)
    task.kd = 1.0
    task.kp = 100.0
    assert task.kd == 1.0  # an explicit kd is kept


def test_task_without_desired_holds_its_start(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    tasks = [PositionTask("h", "r_hand"), OrientationTask("o", "chest"), FullPostureTask("p"),
             CoMTask("c"), PoseTask("f", "l_sole")]
    for t in tasks:
        t.bind(icub)
        t.update()
        np.testing.assert_allclose(t.error, 0.0, atol=1e-12)


def test_orientation_error_is_world_rotation_vector(icub):
    icub.update(icub.home, np.zeros(icub.nv))
    task = OrientationTask("o", "chest")
    task.bind(icub)
    R = icub.rotation("chest")
    w = np.array([0.1, -0.2, 0.05])
    task.set_desired(pin.exp3(w) @ R)
    task.update()
    np.testing.assert_allclose(task.error, w, atol=1e-12)


def test_bad_task_input(icub):
    with pytest.raises(InvalidValueError, match="kp"):
        CoMTask("c", kp=-1.0)
    with pytest.raises(InvalidValueError, match="kd"):
        CoMTask("c", kd=float("nan"))
    with pytest.raises(InvalidValueError, match="weight"):
        CoMTask("c", weight=-2)
    with pytest.raises(InvalidValueError, match="level"):
        CoMTask("c", level=-1)
    with pytest.raises(ShapeError, match="axes"):
        CoMTask("c", axes="xw")
    with pytest.raises(UnknownFrameError, match="r_hand"):
        PositionTask("h", "r_hnd").bind(icub)
    with pytest.raises(UnknownJointError, match="r_elbow"):
        PartialPostureTask("p", joints=["r_elbw"]).bind(icub)
    with pytest.raises(DuplicateNameError):
        PartialPostureTask("p", joints=["r_elbow", "r_elbow"]).bind(icub)
    task = PositionTask("h", "r_hand")
    task.bind(icub)
    with pytest.raises(ShapeError, match=r"expected shape \(3,\)"):
        task.set_desired([1.0, 2.0])
    with pytest.raises(ShapeError):
        task.weight = [1.0, 2.0]
    posture = FullPostureTask("p")
    posture.bind(icub)
    with pytest.raises(ShapeError, match=r"\(32,\)"):
        posture.set_desired(np.zeros(5))
    with pytest.raises(InvalidValueError):
        PlanarContact("c", "l_sole", [[0, 0, 0]], mu=0.0)
    with pytest.raises(ShapeError):
        PlanarContact("c", "l_sole", [[0, 0]])
    torque = TorqueTask("t", joints=["r_elbow"])
    torque.bind(icub)
    with pytest.raises(ShapeError):
        torque.set_desired([1.0, 2.0])
