"""ocra-plot: a telemetry .npz to a readable PNG; bad input gives one line and exit 1 or 2."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_icub.plot_cli import main
from ocra_utils import Recorder


def _run(tmp_path, n=400):
    rec = Recorder(meta={"joints": [f"j{i}" for i in range(6)]})
    for k in range(n):
        t = k * 1e-3
        rec.record(t=t, tau=np.sin(t + np.arange(6)), tau_ratio=np.abs(np.sin(t + np.arange(6))),
                   com=np.array((0.0, 0.03 * np.sin(t), 0.5)),
                   com_ref=np.array((0.0, 0.03 * np.sin(t), 0.5)),
                   cycle_time=2e-4 + (0.02 if k == 0 else 0.0), **{
                       "error/com": np.array((1e-4, 0.0, 0.0)) * np.exp(-t),
                       "error/r_hand": 0.1 * np.exp(-3 * t),
                       "force/l_sole": np.array((0, 0, 160.0, 0, 0, 0)),
                       "qp_force/l_sole": np.array((0, 0, 161.0)),
                       "time/solve": 5e-5, "speed": t})
    path = tmp_path / "run.npz"
    rec.save(path)
    return path


def test_writes_the_png_next_to_the_file_or_where_asked(tmp_path, capsys):
    path = _run(tmp_path)
    assert main([str(path)]) == 0
    png = path.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    out = tmp_path / "other.png"
    assert main([str(path), "-o", str(out), "--channel", "speed", "--title", "t"]) == 0
    assert out.stat().st_size > 20_000
    assert str(out) in capsys.readouterr().out


@pytest.mark.parametrize("content, message", [
    (b"not a zip", "expected a telemetry .npz file"),
    (None, "No such file"),
])
def test_unreadable_files_give_one_line_and_exit_1(tmp_path, capsys, content, message):
    path = tmp_path / "bad.npz"
    if content is not None:
        path.write_bytes(content)
    assert main([str(path)]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_nothing_to_plot_and_bad_arguments(tmp_path, capsys):
    path = tmp_path / "q.npz"
    np.savez(path, t=np.arange(3.0), q=np.ones((3, 2)))
    assert main([str(path)]) == 1
    assert "nothing to plot" in capsys.readouterr().err
    assert main([str(path), "--channel", "qq"]) == 1
    assert "did you mean 'q'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main([str(path), "-o", str(path)])
    assert exc.value.code == 2 and "overwrite" in capsys.readouterr().err
