"""ICubSim: the MuJoCo iCub as a RobotInterface (start state, step order, wrenches, pushes)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ocra_control import RobotInterface
from ocra_icub import ICubSim, load_model
from ocra_utils import InvalidValueError, OcraError, ShapeError, UnknownNameError

G = 9.81


@pytest.fixture(scope="module")
def sim():
    with ICubSim(visual=False) as s:
        yield s


def test_is_a_robot_interface_in_pinocchio_conventions(sim):
    assert isinstance(sim, RobotInterface)
    sim.reset()
    q, v = sim.state()
    assert q.shape == (sim.model.nq,) and v.shape == (sim.model.nv,)
    np.testing.assert_array_equal(q[7:], sim.model.home[7:])  # the home joints
    np.testing.assert_allclose(q[3:7], sim.model.home[3:7], atol=1e-3)  # settled: tilted < 1 mrad
    assert np.all(v == 0.0) and sim.time == 0.0


def test_start_is_settled_on_both_soles(sim):
    """At home, soles flat, a fraction of a millimetre in the floor, the weight carried."""
    sim.reset()
    assert 0.0 < sim.settle_depth < 5e-4
    wrenches = sim.contact_wrenches()
    weight = sim.mjmodel.body_mass.sum() * -sim.mjmodel.opt.gravity[2]
    total = sum(wrenches.values())
    assert total[2] == pytest.approx(weight, rel=1e-6)
    for w in wrenches.values():  # both feet loaded
        assert w[2] > 0.2 * weight
    # holding the torques mj_inverse gives, nothing moves
    _m, d = sim.mjmodel, sim.data
    hold = sim.state_map.ctrl_to_torques(d.ctrl).copy()
    for _ in range(20):
        sim.step(hold)
    _, v = sim.state()
    assert np.abs(v).max() < 1e-3


def test_step_order_torque_acts_on_the_state_it_was_computed_from(sim):
    """One step equals MuJoCo's mj_step from the same state with the same controls."""
    sim.reset()
    rng = np.random.default_rng(0)
    tau = rng.uniform(-1, 1, sim.model.na)
    ref = mujoco.MjData(sim.mjmodel)
    ref.qpos[:], ref.qvel[:], ref.ctrl[:] = sim.data.qpos, sim.data.qvel, 0.0
    sim.state_map.torques_to_ctrl(tau, ref.ctrl)
    mujoco.mj_step(sim.mjmodel, ref)
    sim.step(tau)
    np.testing.assert_array_equal(sim.data.qpos, ref.qpos)
    np.testing.assert_array_equal(sim.data.qvel, ref.qvel)
    assert sim.time == pytest.approx(sim.dt)


def test_contact_wrench_moment_is_about_the_sole_frame(sim):
    """Standing still, each sole's wrench matches the centre of pressure inside the sole."""
    sim.reset()
    model = sim.model
    model.update(*sim.state())
    for sole, w in sim.contact_wrenches().items():
        R = model.rotation(sole)
        f, m = R.T @ w[:3], R.T @ w[3:]  # in the sole frame
        cop = np.array((-m[1] / f[2], m[0] / f[2]))
        corners = model.sole_corners[sole]
        assert corners[:, 0].min() < cop[0] < corners[:, 0].max()
        assert corners[:, 1].min() < cop[1] < corners[:, 1].max()


def test_push_is_a_world_force_for_its_duration(sim):
    sim.reset()
    mass = sim.mjmodel.body_mass.sum()
    chest = sim.mjmodel.body("chest").id
    sim.push("chest", (0.0, 50.0, 0.0), 0.005)
    seen = []
    hold = sim.state_map.ctrl_to_torques(sim.data.ctrl).copy()
    for _ in range(8):
        sim.step(hold)
        seen.append(sim.data.xfrc_applied[chest, 1])
    assert seen == [50.0] * 5 + [0.0] * 3
    assert mass > 30
    with pytest.raises(UnknownNameError, match="chest"):
        sim.push("chestt", (1.0, 0.0, 0.0), 0.1)
    with pytest.raises(ShapeError):
        sim.push("chest", (1.0, 0.0), 0.1)
    with pytest.raises(InvalidValueError):
        sim.push("chest", (1.0, 0.0, 0.0), -1.0)


def test_bad_torques_are_refused_before_anything_moves(sim):
    sim.reset()
    qpos = sim.data.qpos.copy()
    with pytest.raises(ShapeError, match=r"expected shape \(32,\)"):
        sim.step(np.zeros(3))
    with pytest.raises(InvalidValueError, match="finite"):
        sim.step(np.full(sim.model.na, np.nan))
    np.testing.assert_array_equal(sim.data.qpos, qpos)


def test_fixed_base_has_no_floor_contact():
    with ICubSim(fixed_base=True, visual=False) as fixed:
        assert not fixed.model.floating_base
        q, _v = fixed.state()
        assert q.shape == (32,) and fixed.settle_depth == 0.0
        fixed.step(np.zeros(32))
        assert fixed.data.ncon == 0
        assert all(np.all(w == 0) for w in fixed.contact_wrenches().values())


def test_given_model_is_simulated_as_is():
    model = load_model(torque_limits={"r_elbow": 7.0})
    with ICubSim(model, visual=False) as s:
        assert s.model is model
        i = s.state_map.actuators[model.joint_index("r_elbow")]
        assert s.mjmodel.actuator_ctrlrange[i, 1] == 7.0


def test_telemetry_channels_record(sim):
    from ocra_utils import Recorder

    sim.reset()
    rec = Recorder()
    hold = sim.state_map.ctrl_to_torques(sim.data.ctrl).copy()
    for _ in range(3):
        sim.step(hold)
        rec.record(t=sim.time, **sim.telemetry())
    data = rec.as_dict()
    assert data["force/l_sole"].shape == (3, 6) and data["com"].shape == (3, 3)
    np.testing.assert_allclose(data["com"][-1], sim.com())


def test_a_start_in_the_air_is_kept_as_given():
    model = load_model()
    q0 = model.home.copy()
    q0[2] += 0.05
    with ICubSim(model, visual=False, q0=q0) as s:
        assert s.settle_depth == 0.0 and s.data.ncon == 0
        np.testing.assert_allclose(s.state()[0], q0, atol=1e-15)
        s.step(np.zeros(model.na))
        assert s.state()[1][2] < 0  # falling (base z velocity, base axes: yawed by pi)
    with pytest.raises(ShapeError, match="finite"):
        ICubSim(model, visual=False, q0=np.full(model.nq, np.nan))


def test_the_simulation_page_example_runs(capsys):
    """docs/simulation.md's first example: 1 s of standing, the left sole's wrench."""
    import re
    from pathlib import Path

    page = Path(__file__).resolve().parents[2] / "docs" / "simulation.md"
    code = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)[0]
    code = code.replace("ICubSim()", "ICubSim(visual=False)")
    namespace: dict[str, object] = {}
    exec(compile(code, "simulation.md", "exec"), namespace)
    wrench = np.array(capsys.readouterr().out.strip("[] \n").split(), dtype=float)
    weight = namespace["sim"].mjmodel.body_mass.sum() * G
    assert wrench.shape == (6,) and 0.3 * weight < wrench[2] < 0.7 * weight


@pytest.mark.parametrize("call", [
    lambda s: s.step("chest"),
    lambda s: s.step({}),
    lambda s: s.push(np.zeros((2, 3)), [1.0, 0.0, 0.0], 0.1),
    lambda s: s.push("chest", "x", 0.1),
    lambda s: s.push("chest", [1.0, 0.0, 0.0], "0.1"),
    lambda s: s.body_position({"a": 1}),
])
def test_wrong_arguments_raise_typed_errors_and_change_nothing(sim, call):
    before = sim.state()
    with pytest.raises(OcraError):
        call(sim)
    after = sim.state()
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
