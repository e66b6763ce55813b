"""MuJoCo and Pinocchio agree on the same iCub, through ocra_icub.mjstate.StateMap.

For random states: frame placements and velocities, the CoM, the mass matrix and the bias
forces (with the velocity map qvel = T(q) v and its derivative).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from ocra_icub import load_model
from ocra_icub.mjstate import StateMap
from ocra_icub.scene import build_scene
from ocra_utils import ModelError, ShapeError
from tests.conftest import random_state

BODIES = ("l_sole", "r_sole", "r_hand", "l_hand", "chest", "head", "root_link", "r_lower_leg")


@pytest.fixture(scope="module", params=[True, False], ids=["floating", "fixed"])
def pair(request):
    model = load_model(floating_base=request.param)
    mj = build_scene(model, visual=False)
    return model, mj, mujoco.MjData(mj), StateMap(model, mj)


def _world_twist(mj, data, body):
    """MuJoCo's [linear; angular] velocity of a body origin, world axes.

    ``mj_objectVelocity`` gives the velocity at the body's centre of mass ``xipos``.
    """
    out = np.zeros(6)
    mujoco.mj_objectVelocity(mj, data, mujoco.mjtObj.mjOBJ_BODY, body, out, 0)
    omega, v_com = out[:3], out[3:]
    return np.concatenate([v_com + np.cross(omega, data.xpos[body] - data.xipos[body]), omega])


@pytest.mark.parametrize("seed", range(4))
def test_kinematics_and_dynamics_agree(pair, seed):
    model, mj, data, smap = pair
    q, v = random_state(model, np.random.default_rng(seed))
    smap.to_mujoco(q, v, data.qpos, data.qvel)
    mujoco.mj_forward(mj, data)
    model.update(q, v)
    pmodel, pdata = model.model, model.data
    pin.forwardKinematics(pmodel, pdata, q, v)
    pin.updateFramePlacements(pmodel, pdata)
    for body in BODIES:
        fid = model.frame_id(body)
        bid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, body)
        placement = pdata.oMf[fid]
        np.testing.assert_allclose(data.xpos[bid], placement.translation, atol=1e-12)
        np.testing.assert_allclose(data.xmat[bid].reshape(3, 3), placement.rotation, atol=1e-12)
        twist = pin.getFrameVelocity(pmodel, pdata, fid, pin.LOCAL_WORLD_ALIGNED).vector
        scale = 1.0 + np.abs(twist).max()
        np.testing.assert_allclose(_world_twist(mj, data, bid), twist, atol=1e-12 * scale)
    if model.floating_base:  # (a fixed base's Pinocchio CoM leaves out the welded root link)
        np.testing.assert_allclose(data.subtree_com[1], model.com, atol=1e-12)

    T = smap.velocity_map(q)
    M_mj = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, data, M_mj)
    M_pin = model.M
    np.testing.assert_allclose(T.T @ M_mj @ T, M_pin, atol=1e-12 * np.abs(M_pin).max())
    # h_pin = T^T (c_mj + M_mj Tdot v), Tdot v = [R (omega x v_lin); 0]
    Tdot_v = np.zeros(mj.nv)
    if model.floating_base:
        R = pin.Quaternion(q[6], *q[3:6]).normalized().matrix()
        Tdot_v[smap.base_dof:smap.base_dof + 3] = R @ np.cross(v[3:6], v[:3])
    h = T.T @ (data.qfrc_bias + M_mj @ Tdot_v)
    np.testing.assert_allclose(h, model.h, atol=1e-10 * np.abs(model.h).max())


def test_round_trip_and_quaternion_order(pair):
    model, _mj, data, smap = pair
    q, v = random_state(model, np.random.default_rng(7))
    smap.to_mujoco(q, v, data.qpos, data.qvel)
    q2, v2 = smap.to_pinocchio(data.qpos, data.qvel)
    np.testing.assert_allclose(q2, q, atol=1e-15)
    np.testing.assert_allclose(v2, v, atol=1e-15)
    if model.floating_base:  # MuJoCo w first, Pinocchio w last
        np.testing.assert_array_equal(data.qpos[3:7], [q[6], q[3], q[4], q[5]])
        np.testing.assert_allclose(data.qvel[:3], pin.Quaternion(q[6], *q[3:6]).matrix() @ v[:3])


def test_joints_and_actuators_are_matched_by_name(pair):
    model, mj, _, smap = pair
    for i, name in enumerate(model.joint_names):
        jid = mj.actuator_trnid[smap.actuators[i], 0]
        assert mj.joint(jid).name == name == mj.actuator(smap.actuators[i]).name
        assert smap.joint_dofs[i] == mj.jnt_dofadr[jid]
        assert mj.actuator_ctrlrange[smap.actuators[i], 1] == model.tau_max[i]
    # MuJoCo lists the joints in another order: the map is not the identity
    assert not np.array_equal(smap.joint_dofs, np.arange(model.base_dofs, model.nv))
    ctrl = np.zeros(mj.nu)
    tau = np.arange(model.na, dtype=float)
    smap.torques_to_ctrl(tau, ctrl)
    np.testing.assert_array_equal(smap.ctrl_to_torques(ctrl), tau)


def test_same_mass_and_massless_soles(pair):
    model, mj, _, _ = pair
    assert mj.body_mass.sum() == pytest.approx(model.mass, rel=1e-12)
    for sole in model.sole_frames:
        assert mj.body_mass[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, sole)] == 0.0


def test_mismatched_models_are_refused(pair):
    model, mj, data, smap = pair
    other = load_model(floating_base=not model.floating_base)
    with pytest.raises(ModelError, match="free joint"):
        StateMap(other, mj)
    with pytest.raises(ShapeError, match="expected shapes"):
        smap.to_mujoco(np.zeros(3), np.zeros(model.nv), data.qpos, data.qvel)
