"""Offscreen pictures of the simulated iCub (needs an OpenGL: MUJOCO_GL=osmesa, libosmesa6)."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_icub import ICubSim
from ocra_icub.sim import write_png


@pytest.fixture(scope="module")
def sim():
    with ICubSim() as s:
        try:
            s.render(width=64, height=48)
        except Exception as exc:  # no OpenGL on this machine
            pytest.skip(f"offscreen rendering unavailable ({exc}); see .ci/run")
        yield s


def test_render_shows_the_robot_and_writes_a_png(sim, tmp_path):
    path = tmp_path / "icub.png"
    image = sim.render(path, width=320, height=240)
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000
    # the robot (red shells) is in the middle of the picture
    middle = image[60:200, 110:210].astype(int)
    red = (middle[..., 0] > 120) & (middle[..., 0] > middle[..., 1] + 60)
    assert red.mean() > 0.05
    # the camera follows the robot: another state gives another picture
    q, v = sim.state()
    q[7:] = 0.0
    sim.state_map.to_mujoco(q, v, sim.data.qpos, sim.data.qvel)
    import mujoco

    mujoco.mj_forward(sim.mjmodel, sim.data)
    assert np.abs(sim.render(width=320, height=240).astype(int) - image).mean() > 1.0
    sim.reset()


def test_write_png_checks_its_input(tmp_path):
    from ocra_utils import ShapeError

    with pytest.raises(ShapeError, match=r"\(h, w, 3\)"):
        write_png(tmp_path / "x.png", np.zeros((4, 4)))


def test_viewer_without_a_display_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with ICubSim(visual=False) as s:
        assert s.open_viewer() is False
        assert s.sync() is False
    err = capsys.readouterr().err
    assert "no display" in err and err.count("\n") == 1
