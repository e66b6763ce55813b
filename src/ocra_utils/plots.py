"""Plots of a recorded run (see :mod:`ocra_utils.telemetry`).

matplotlib is optional (``pip install 'ocra-python[plot]'``): it is imported only when a
plot is drawn, and drawn with the Agg renderer on a standalone figure, so it neither needs a
display nor changes the backend of the calling process's ``pyplot``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidValueError, UnknownNameError
from .telemetry import META_KEY, Recorder

__all__ = ["CHANNELS", "check_matplotlib", "load_run_data", "plot_run"]

_MAX_LEGEND = 8  # more lines than this in a panel: no legend
_TOP_TORQUES = 4  # joints drawn by name in the torque panel
_BUDGET = 1e-3  # the 1 kHz cycle budget [s]

#: The channel names :func:`plot_run` understands (SI units; one row per control cycle).
CHANNELS: dict[str, str] = {
    "t": "time [s] (the x axis; the cycle index when absent)",
    "error/<task>": "a task's error, vector or scalar [m or rad]: drawn as its norm, log scale",
    "com, com_ref": "measured and reference centre of mass (3,) [m]: the lateral (y) sway",
    "tau_ratio": "|tau| / tau_max per joint: the envelope and the largest joints",
    "tau": "joint torques [Nm]: the joints with the largest peaks (when no tau_ratio)",
    "force/<contact>": "measured contact force (3,) or wrench (6,) [N, Nm]: the normal force",
    "qp_force/<contact>": "the QP's force on that contact (3,) [N]: dashed, beside it",
    "cycle_time, time/<phase>": "seconds per cycle or phase: ms, log scale, the 1 ms budget",
    "eom_residual": "relative equations-of-motion residual: log scale",
}


def check_matplotlib() -> None:
    """Raise :class:`ModuleNotFoundError` (with the install command) if matplotlib is missing.

    Call it before a long run whose end is a plot.
    """
    _import_matplotlib()


def _import_matplotlib() -> tuple[Any, Any]:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ModuleNotFoundError(
            "plotting needs matplotlib, which is not installed; install it with "
            "`pip install matplotlib` or `pip install 'ocra-python[plot]'`"
        ) from exc
    return Figure, FigureCanvasAgg


def load_run_data(
    run: str | os.PathLike[str] | Mapping[str, Any] | Recorder,
) -> dict[str, np.ndarray]:
    """``{channel: array}`` from a ``.npz`` path, a dict of arrays or a :class:`Recorder`."""
    if isinstance(run, Recorder):
        return run.as_dict()
    if isinstance(run, (str, os.PathLike)):
        return dict(Recorder.load(run))
    if isinstance(run, Mapping):
        return {str(k): np.asarray(v) for k, v in run.items() if k != META_KEY}
    raise InvalidValueError(
        f"run: expected a .npz path, a dict of arrays or a Recorder, got {type(run).__name__}"
    )


def _rows(values: np.ndarray, n: int, name: str) -> np.ndarray:
    """``values`` as an ``(n, k)`` float array (one row per cycle)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0 or arr.shape[0] != n:
        raise InvalidValueError(
            f"channel {name!r}: expected a leading cycle axis of length {n} (the length of "
            f"'t'), got shape {arr.shape}"
        )
    return arr.reshape(n, -1)


def plot_run(
    run: str | os.PathLike[str] | Mapping[str, Any] | Recorder,
    out_png: str | os.PathLike[str],
    channels: Iterable[str] = (),
    *,
    title: str | None = None,
    dpi: int = 100,
    joint_names: Iterable[str] | None = None,
) -> Path:
    """Plot a run in stacked panels sharing the time axis, and write a PNG.

    Panels, each drawn only when its channels exist (names: :data:`CHANNELS`):

    1. task errors: the norm ``‖e‖`` of each ``error/...`` channel [m or rad], log scale;
    2. the CoM sway: ``com`` and ``com_ref``, lateral (y) component [mm];
    3. torques: ``tau_ratio`` (``|tau| / tau_max``): the largest over the joints and the
       :data:`_TOP_TORQUES` joints with the largest peaks, by name, and the limit 1; without
       it, ``tau`` [N·m] of the joints with the largest peaks;
    4. contact forces: the normal (z) component of each ``force/...`` channel [N], and of
       the QP's ``qp_force/...`` beside it (dashed);
    5. timings: ``cycle_time`` and every ``time/...`` channel [ms], log scale, with the
       1 ms budget of a 1 kHz loop;
    6. ``eom_residual``, log scale;
    7. one panel per name in ``channels`` (one line per component).

    The time axis is the ``t`` channel [s] if there is one, else the cycle index.

    Args:
        run: a ``.npz`` file written by :meth:`Recorder.save`, a ``{name: array}`` dict with
            a leading cycle axis (as :meth:`Recorder.as_dict`), or a :class:`Recorder`.
        out_png: the image to write.
        channels: names of further channels to draw.
        title: a title over the figure.
        dpi: resolution of the image.
        joint_names: names of the joints (the columns of ``tau``/``tau_ratio``) for the
            legend; default: the run's ``meta["joints"]`` if it has one, else indices.

    Returns:
        the path of the written image.

    Raises:
        ModuleNotFoundError: matplotlib is not installed.
        UnknownNameError: a name in ``channels`` is not in the run.
        InvalidValueError: there is nothing to plot, or the arrays do not share one length.
    """
    Figure, FigureCanvasAgg = _import_matplotlib()
    meta = getattr(run, "meta", None)
    if isinstance(run, (str, os.PathLike)):
        loaded = Recorder.load(run)
        meta, data = loaded.meta, dict(loaded)
    else:
        data = load_run_data(run)
    if joint_names is None and isinstance(meta, Mapping) and "joints" in meta:
        joint_names = meta["joints"]
    names = list(joint_names) if joint_names is not None else None
    extra = list(channels)
    for name in extra:
        if name not in data:
            raise UnknownNameError(name, data, "among the run's channels")

    if "t" in data:
        x = np.asarray(data["t"], dtype=float).reshape(-1)
        xlabel = "time [s]"
    else:
        lengths = {np.shape(v)[0] for v in data.values() if np.ndim(v) > 0}
        if len(lengths) != 1:
            raise InvalidValueError(
                f"run: expected every channel to have the same number of cycles, got {lengths}"
            )
        x = np.arange(lengths.pop(), dtype=float)
        xlabel = "cycle"
    n = x.shape[0]

    def joint(j: int) -> str:
        return names[j] if names is not None and j < len(names) else f"joint {j}"

    # one panel: (ylabel, [(label, values (n,), style)], log scale, horizontal line or None)
    panels: list[tuple[str, list[tuple[str, np.ndarray, str]], bool, float | None]] = []
    errors = [k for k in data if k.startswith("error/")]
    if errors:
        lines = []
        for name in errors:
            rows = _rows(data[name], n, name)
            norm = np.abs(rows[:, 0]) if rows.shape[1] == 1 else np.linalg.norm(rows, axis=1)
            lines.append((f"{name[len('error/'):]} ‖e‖", norm, "-"))
        panels.append(("task error [m or rad]", lines, True, None))
    if "com" in data and "com_ref" in data:
        com, ref = _rows(data["com"], n, "com"), _rows(data["com_ref"], n, "com_ref")
        panels.append(("CoM y [mm]", [("reference", 1e3 * ref[:, 1], "--"),
                                      ("measured", 1e3 * com[:, 1], "-")], False, None))
    if "tau_ratio" in data or ("tau" in data and "tau" not in extra):
        ratio = "tau_ratio" in data
        rows = np.abs(_rows(data["tau_ratio" if ratio else "tau"], n, "tau"))
        top = np.argsort(np.nan_to_num(rows).max(axis=0))[::-1][:_TOP_TORQUES]
        lines = [(joint(j), rows[:, j], "-") for j in top]
        if ratio:
            lines.insert(0, ("largest of all joints", rows.max(axis=1), "envelope"))
            panels.append(("|τ| / τ_max", lines, False, 1.0))
        else:
            panels.append(("|τ| [N·m]", lines, False, None))
    forces = [k for k in data if k.startswith("force/")]
    if forces:
        lines = []
        for name in forces:
            contact = name[len("force/"):]
            lines.append((f"{contact} (measured)", _rows(data[name], n, name)[:, 2], "-"))
            planned = f"qp_force/{contact}"
            if planned in data:
                lines.append((f"{contact} (QP)", _rows(data[planned], n, planned)[:, 2], "--"))
        panels.append(("normal force [N]", lines, False, None))
    timings = [k for k in ("cycle_time",) if k in data]
    timings += sorted((k for k in data if k.startswith("time/")), key=lambda k: k != "time/solve")
    if timings:
        lines = [(k[len("time/"):] if k.startswith("time/") else "cycle (model + control)",
                  1e3 * _rows(data[k], n, k)[:, 0], "-") for k in timings]
        panels.append(("time [ms]", lines, True, 1e3 * _BUDGET))
    if "eom_residual" in data:
        panels.append(("EoM residual (relative)",
                       [("eom_residual", _rows(data["eom_residual"], n, "eom_residual")[:, 0],
                         ".")], True, None))
    for name in extra:
        if name.startswith(("error/", "time/")) or name in ("tau_ratio", "eom_residual"):
            continue  # already drawn above
        rows = _rows(data[name], n, name)
        panels.append((name, [(name if rows.shape[1] == 1 else f"{name}[{j}]", rows[:, j], "-")
                              for j in range(rows.shape[1])], False, None))
    if not panels:
        raise InvalidValueError(
            "nothing to plot: the run has no 'error/...', 'tau', 'tau_ratio', 'force/...', "
            f"'time/...' or 'cycle_time' channel and no channels were named; it has "
            f"{sorted(data)}"
        )

    height = 1.0 + 2.2 * len(panels)  # inches; fixed margins (no layout engine: one draw)
    fig = Figure(figsize=(10.0, height))
    FigureCanvasAgg(fig)
    top = 1.0 - (0.55 if title else 0.25) / height
    fig.subplots_adjust(left=0.09, right=0.80, bottom=0.6 / height, top=top, hspace=0.15)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (ylabel, lines, log, hline) in zip(axes, panels, strict=True):
        for label, values, style in lines:
            if log:
                values = np.where(values > 0, values, np.nan)
            if style == "envelope":  # a wide grey band under the lines it bounds
                ax.plot(x, values, color="0.6", linewidth=4.0, alpha=0.6, label=label)
            else:
                ax.plot(x, values, style, linewidth=1.0, markersize=2, label=label)
        if hline is not None:
            ax.axhline(hline, color="tab:red", linestyle=":", linewidth=1.2,
                       label="1 ms budget" if log else "limit")
        if log:
            ax.set_yscale("log")
            positive = [v[np.isfinite(v) & (v > 0)] for _, v, _ in lines]
            finite = np.concatenate(positive) if positive else np.zeros(0)
            if finite.size:  # clip: a first-cycle spike or a 1e-16 start flatten the rest
                lo, hi = float(np.percentile(finite, 0.5)), float(np.percentile(finite, 99.9))
                if hline is not None:  # the budget line in view
                    lo, hi = min(lo, hline), max(hi, hline)
                lo = max(lo, hi * 1e-6)
                ax.set_ylim(lo / 2, hi * 2)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3, which="both" if log else "major")
        if len(lines) + (hline is not None) <= _MAX_LEGEND:
            ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize="small",
                      frameon=False)
    axes[-1].set_xlabel(xlabel)
    if title:
        fig.suptitle(title)
    out = Path(out_png)
    fig.savefig(out, dpi=dpi)
    return out
