"""RobotModel: dynamics against Pinocchio, Jacobians and drifts against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ocra_control import RobotModel
from ocra_utils import (
    InvalidValueError,
    ModelError,
    ShapeError,
    UnknownFrameError,
    UnknownJointError,
)
from tests.conftest import random_state

EPS = 1e-6


def _fd_along(model: RobotModel, q, v, fn, direction, eps=EPS):
    """Central difference of fn(model state) along q(t) = q (+) direction t, at velocity v."""
    model.update(pin.integrate(model.model, q, direction * eps), v)
    plus = fn()
    model.update(pin.integrate(model.model, q, -direction * eps), v)
    minus = fn()
    model.update(q, v)
    return (plus - minus) / (2 * eps)


@pytest.mark.parametrize("robot", ["icub", "panda"])
def test_dynamics_match_pinocchio(robot, request):
    model = request.getfixturevalue(robot)
    rng = np.random.default_rng(0)
    q, v = random_state(model, rng)
    model.update(q, v)
    data = model.model.createData()
    M = pin.crba(model.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(model.M, M, atol=1e-12)
    np.testing.assert_allclose(model.h, pin.rnea(model.model, data, q, v, np.zeros(model.nv)),
                               atol=1e-10)
    np.testing.assert_allclose(model.mass_matrix_inverse() @ model.M, np.eye(model.nv), atol=1e-8)
    np.testing.assert_allclose(model.com, pin.centerOfMass(model.model, data, q), atol=1e-12)


@pytest.mark.parametrize("robot,frame", [("icub", "r_hand"), ("icub", "l_sole"),
                                         ("panda", "panda_hand_tcp")])
def test_frame_jacobian_and_drift_finite_differences(robot, frame, request):
    model = request.getfixturevalue(robot)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, v = random_state(model, rng)
        model.update(q, v)
        J = model.jacobian(frame)
        drift = model.drift(frame)
        dq = rng.normal(size=model.nv)
        lin = _fd_along(model, q, v, lambda f=frame: model.position(f), dq)
        np.testing.assert_allclose(J[:3] @ dq, lin, atol=1e-6)
        # angular: log of the relative rotation, world axes
        model.update(pin.integrate(model.model, q, dq * EPS), v)
        Rp = model.rotation(frame)
        model.update(pin.integrate(model.model, q, -dq * EPS), v)
        Rm = model.rotation(frame)
        model.update(q, v)
        np.testing.assert_allclose(J[3:] @ dq, pin.log3(Rp @ Rm.T) / (2 * EPS), atol=1e-6)
        # drift = d/dt (J v) along the motion with dv = 0 (classical acceleration)
        def twist(f=frame, v=v):
            return model.jacobian(f) @ v
        # at dv = 0 the velocity stays v: moving q along v
        fd = _fd_along(model, q, v, twist, v)
        np.testing.assert_allclose(drift, fd, atol=1e-5)


def test_com_jacobian_and_drift(icub):
    rng = np.random.default_rng(2)
    q, v = random_state(icub, rng)
    icub.update(q, v)
    dq = rng.normal(size=icub.nv)
    fd = _fd_along(icub, q, v, lambda: icub.com.copy(), dq)
    np.testing.assert_allclose(icub.Jcom @ dq, fd, atol=1e-6)
    fd = _fd_along(icub, q, v, lambda: icub.Jcom @ v, v)
    np.testing.assert_allclose(icub.com_drift, fd, atol=1e-5)


def test_icub_model_facts(icub):
    assert icub.floating_base and icub.nq == 39 and icub.nv == 38 and icub.na == 32
    assert abs(icub.mass - 33.06) < 0.05
    assert np.all(icub.tau_max < 100), "no placeholder 50000 Nm limits may survive"
    assert icub.tau_max[icub.joint_index("l_hip_pitch")] == pytest.approx(55.5)
    icub.update(icub.home, np.zeros(icub.nv))
    for sole in icub.sole_frames:
        assert abs(icub.position(sole)[2]) < 1e-4  # on the ground
        np.testing.assert_allclose(icub.rotation(sole), np.eye(3), atol=1e-6)  # flat, facing +x
    feet_x = [icub.position(s)[0] + icub.sole_corners[s][:, 0] for s in icub.sole_frames]
    assert min(np.min(x) for x in feet_x) < icub.com[0] < max(np.max(x) for x in feet_x)


def test_unknown_names_suggest(icub):
    with pytest.raises(UnknownFrameError, match="r_hand"):
        icub.frame_id("r_hnd")
    with pytest.raises(UnknownFrameError) as info:
        icub.frame_id("torso")  # OCRA's task sets used it; this variant has none
    assert "torso" in str(info.value)
    with pytest.raises(UnknownJointError, match="l_knee"):
        icub.joint_index("l_kne")


def test_bad_states_raise_and_keep_previous(icub):
    q = icub.home.copy()
    icub.update(q, np.zeros(icub.nv))
    com = icub.com.copy()
    with pytest.raises(ShapeError, match=r"q: expected shape \(39,\)"):
        icub.update(q[:-1], np.zeros(icub.nv))
    with pytest.raises(ShapeError, match="v"):
        icub.update(q, np.zeros(3))
    bad = q.copy()
    bad[10] = np.nan
    with pytest.raises(InvalidValueError, match="NaN"):
        icub.update(bad, np.zeros(icub.nv))
    bad = q.copy()
    bad[3:7] = 0.0
    with pytest.raises(InvalidValueError, match="quaternion"):
        icub.update(bad, np.zeros(icub.nv))
    np.testing.assert_array_equal(icub.com, com)


def test_limit_overrides(panda):
    panda.set_torque_limit("panda_joint1", 40.0)
    assert panda.tau_max[0] == 40.0
    with pytest.raises(InvalidValueError):
        panda.set_torque_limit("panda_joint1", -1.0)
    with pytest.raises(InvalidValueError):
        panda.set_position_limits("panda_joint2", 1.0, 0.5)
    with pytest.raises(UnknownJointError):
        panda.set_velocity_limit("nope", 1.0)


def test_from_urdf_errors(tmp_path):
    with pytest.raises(ModelError, match="does not exist"):
        RobotModel.from_urdf(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link/></robot>")
    with pytest.raises(ModelError, match="could not load"):
        RobotModel.from_urdf(bad)


@pytest.mark.parametrize("robot", ["icub", "panda"])
def test_stacked_frame_jacobians_are_pinocchio_s(robot, request):
    """The frames' Jacobians and twists computed in one pass equal getFrameJacobian's and
    J v, for frames tracked before and after an update."""
    model = request.getfixturevalue(robot)
    names = [f.name for f in model.model.frames][1:]
    rng = np.random.default_rng(5)
    picked = [names[i] for i in rng.choice(len(names), size=6, replace=False)]
    for f in picked[:3]:
        model.track_frame(f)
    for step in range(3):
        q, v = random_state(model, rng)
        model.update(q, v)
        if step == 1:
            for f in picked[3:]:
                model.track_frame(f)
        data = model.model.createData()
        pin.computeJointJacobians(model.model, data, q)
        pin.updateFramePlacements(model.model, data)
        for f in picked[: 3 if step == 0 else 6]:
            fid = model.model.getFrameId(f)
            ref = pin.getFrameJacobian(model.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(model.jacobian(f), ref, atol=1e-12)
            np.testing.assert_allclose(model.frame_velocity(f), ref @ v, atol=1e-12)


def test_mirror_upper_fills_the_lower_triangle():
    """For Pinocchio builds that fill only the upper triangle of M and M^-1."""
    from ocra_control.model import _mirror_upper

    rng = np.random.default_rng(2)
    S = rng.normal(size=(6, 6))
    S = S + S.T
    M = np.triu(S)
    _mirror_upper(M)
    np.testing.assert_array_equal(M, S)
