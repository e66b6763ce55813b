"""The closed-loop iCub standing demo meets the issue's tracking figures."""

from __future__ import annotations

import pytest

from ocra_icub.demo import main, run_standing_demo
from ocra_utils import Recorder


@pytest.mark.slow
def test_icub_standing_closed_loop_5s():
    """5 s at 1 kHz, integrated QP accelerations: CoM +-3 cm at 0.5 Hz, hand 10 cm away."""
    summary = run_standing_demo(5.0, solver="daqp", formulation="reduced", check_eom_every=25)
    print(summary.table())
    assert summary.fallbacks == 0
    assert summary.com_rms_error < 5e-3
    assert summary.feet_max_drift < 1e-3
    assert summary.hand_error_at_2s < 1e-2
    assert summary.max_torque_ratio <= 1.0 + 1e-9
    assert summary.max_eom_residual < 1e-8


def test_demo_command_writes_log_and_plot(tmp_path, capsys):
    log, png = tmp_path / "run.npz", tmp_path / "run.png"
    assert main(["--duration", "0.3", "--log", str(log), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "CoM tracking error" in out and "cycle time" in out
    data = Recorder.load(log)
    assert data["tau"].shape == (300, 32)
    assert png.stat().st_size > 10_000
