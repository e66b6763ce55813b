"""Tests of ocra_utils.telemetry (Recorder) and ocra_utils.plots (plot_run)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from ocra_utils import InvalidValueError, ShapeError, UnknownNameError
from ocra_utils.plots import load_run_data, plot_run
from ocra_utils.telemetry import META_KEY, Recorder, RunData


def fill(rec: Recorder, n: int, dt: float = 1e-3, ndof: int = 7) -> None:
    for k in range(n):
        t = k * dt
        rec.record(
            t=t,
            tau=np.sin(t + np.arange(ndof)),
            **{
                "error/com": np.array([np.exp(-t), 0.5 * np.exp(-2 * t), 0.1]),
                "error/posture": float(np.exp(-3 * t)),
                "time/solve": 2e-4 + 1e-5 * np.sin(40 * t),
                "time/model": 1e-4,
                "status": 0.0,
            },
        )


def test_record_shapes_and_values():
    rec = Recorder()
    fill(rec, 10)
    assert len(rec) == 10
    assert rec.channels == [
        "t",
        "tau",
        "error/com",
        "error/posture",
        "time/solve",
        "time/model",
        "status",
    ]
    data = rec.as_dict()
    assert data["t"].shape == (10,)
    assert data["tau"].shape == (10, 7)
    assert data["error/com"].shape == (10, 3)
    assert data["error/posture"].shape == (10,)
    assert rec.shape("tau") == (7,)
    np.testing.assert_allclose(data["t"], np.arange(10) * 1e-3)
    np.testing.assert_allclose(data["tau"][3], np.sin(3e-3 + np.arange(7)))
    assert all(a.dtype == np.float64 for a in data.values())


def test_as_dict_is_a_copy():
    rec = Recorder()
    rec.record(t=0.0, x=np.ones(2))
    data = rec.as_dict()
    data["x"][0, 0] = 42.0
    assert rec.as_dict()["x"][0, 0] == 1.0


def test_growth_by_doubling_keeps_data():
    rec = Recorder(capacity=4)
    assert rec.capacity == 4
    for k in range(37):
        rec.record(t=float(k), v=np.full(3, k), s=float(k))
    assert len(rec) == 37
    assert rec.capacity == 64  # 4 -> 8 -> 16 -> 32 -> 64
    data = rec.as_dict()
    np.testing.assert_array_equal(data["t"], np.arange(37))
    np.testing.assert_array_equal(data["v"], np.repeat(np.arange(37)[:, None], 3, axis=1))
    np.testing.assert_array_equal(data["s"], np.arange(37))


def test_channels_can_come_and_go_with_nan_fill():
    rec = Recorder(capacity=2)
    rec.record(t=0.0, a=1.0)
    rec.record(t=1.0, a=2.0, b=np.array([1.0, 2.0]))
    rec.record(t=2.0, b=np.array([3.0, 4.0]))
    data = rec.as_dict()
    np.testing.assert_array_equal(data["a"], [1.0, 2.0, np.nan])
    np.testing.assert_array_equal(data["b"], [[np.nan, np.nan], [1, 2], [3, 4]])


def test_wrong_shape_names_the_channel_and_records_nothing():
    rec = Recorder()
    rec.record(t=0.0, tau=np.zeros(7), e=1.0)
    with pytest.raises(ShapeError, match=r"channel 'tau': expected shape \(7,\).*got shape \(6,\)"):
        rec.record(t=0.1, e=5.0, tau=np.zeros(6))
    with pytest.raises(ShapeError, match=r"channel 'e': expected shape \(\)"):
        rec.record(t=0.1, e=np.zeros(2))
    with pytest.raises(ShapeError, match="channel 'tau'"):
        rec.record(t=0.1, tau="not numbers")
    with pytest.raises(InvalidValueError, match="t: expected a time"):
        rec.record(t="later")
    assert len(rec) == 1
    rec.record(t=0.2, tau=np.ones(7))  # the failed cycles left nothing behind
    data = rec.as_dict()
    np.testing.assert_array_equal(data["e"], [1.0, np.nan])
    np.testing.assert_array_equal(data["t"], [0.0, 0.2])


def test_bad_constructor_arguments():
    with pytest.raises(InvalidValueError, match="capacity"):
        Recorder(capacity=0)
    with pytest.raises(InvalidValueError, match="capacity"):
        Recorder(capacity=2.5)
    with pytest.raises(InvalidValueError, match="JSON"):
        Recorder(meta={"f": object()})
    rec = Recorder()
    with pytest.raises(InvalidValueError, match="reserved"):
        rec.record(t=0.0, **{META_KEY: 1.0})
    with pytest.raises(UnknownNameError, match="did you mean 'tau'"):
        rec.record(t=0.0, tau=1.0) or rec.shape("tua")


def test_save_load_round_trip(tmp_path):
    meta = {"robot": "panda", "dt": 1e-3, "gains": [1, 2]}
    rec = Recorder(capacity=8, meta=meta)
    fill(rec, 20)
    path = tmp_path / "run.npz"
    rec.save(path)
    data = Recorder.load(path)
    assert isinstance(data, RunData)
    assert isinstance(data, dict)
    assert data.meta == meta
    assert data.channels == rec.channels
    assert list(data) == rec.channels
    for name, arr in rec.as_dict().items():
        np.testing.assert_array_equal(data[name], arr)
        assert data[name].shape == arr.shape
    # the metadata is a plain JSON string, readable without pickle
    with np.load(path, allow_pickle=False) as npz:
        header = json.loads(str(npz[META_KEY]))
    assert header["channels"] == rec.channels
    assert header["cycles"] == 20
    assert header["meta"] == meta


def test_save_uses_the_exact_path_and_load_plain_npz(tmp_path):
    rec = Recorder()
    rec.record(t=0.0, x=1.0)
    rec.save(tmp_path / "run.data")
    assert (tmp_path / "run.data").exists()
    assert not (tmp_path / "run.data.npz").exists()
    np.savez(tmp_path / "plain.npz", t=np.arange(3.0), y=np.ones((3, 2)))
    data = Recorder.load(tmp_path / "plain.npz")
    assert data.meta == {}
    assert data["y"].shape == (3, 2)


def test_empty_recorder_saves(tmp_path):
    rec = Recorder()
    rec.save(tmp_path / "empty.npz")
    data = Recorder.load(tmp_path / "empty.npz")
    assert data["t"].shape == (0,)
    assert "0 cycles" in repr(rec)


def test_plot_run_writes_a_png(tmp_path):
    rec = Recorder(meta={"robot": "test"})
    fill(rec, 500)
    npz = tmp_path / "run.npz"
    rec.save(npz)
    out = plot_run(npz, tmp_path / "run.png", channels=["status"], title="test run")
    assert out == tmp_path / "run.png"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 10_000
    # from a dict (no "t": plotted against the cycle index)
    small = {"tau": rec.as_dict()["tau"][:, :2]}
    assert plot_run(small, tmp_path / "b.png").stat().st_size > 10_000


def test_plot_run_accepts_a_path_a_dict_or_a_recorder(tmp_path):
    rec = Recorder()
    fill(rec, 5)
    rec.save(tmp_path / "run.npz")
    expected = rec.as_dict()
    for run in (rec, expected, tmp_path / "run.npz", str(tmp_path / "run.npz")):
        data = load_run_data(run)
        assert list(data) == list(expected)
        for name, arr in expected.items():
            np.testing.assert_array_equal(data[name], arr)
    with pytest.raises(InvalidValueError, match=r"expected a \.npz path"):
        load_run_data(42)


def test_plot_run_errors(tmp_path):
    rec = Recorder()
    fill(rec, 5)
    with pytest.raises(UnknownNameError, match="did you mean 'status'"):
        plot_run(rec, tmp_path / "x.png", channels=["stauts"])
    with pytest.raises(InvalidValueError, match="nothing to plot"):
        plot_run({"t": np.arange(3.0), "q": np.ones((3, 2))}, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_plot_run_without_matplotlib(tmp_path, monkeypatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib` fail
    with pytest.raises(ModuleNotFoundError, match="needs matplotlib"):
        plot_run({"t": np.arange(3.0), "tau": np.ones((3, 2))}, tmp_path / "x.png")
