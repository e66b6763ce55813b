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

__all__ = ["load_run_data", "plot_run"]

_MAX_LEGEND = 8  # more lines than this in a panel: no legend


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
) -> Path:
    """Plot a run in stacked panels sharing the time axis, and write a PNG.

    Panels, each drawn only when its channels exist:

    1. task errors: every channel named ``error/...``, as the norm ``‖e‖`` of each (the value
       itself for a scalar error);
    2. joint torques ``tau`` [N·m], one line per joint;
    3. timings: ``time/solve`` and every other ``time/...`` channel, recorded in seconds and
       drawn in milliseconds;
    4. one panel per name in ``channels`` (one line per component).

    The time axis is the ``t`` channel [s] if there is one, else the cycle index.

    Args:
        run: a ``.npz`` file written by :meth:`Recorder.save`, a ``{name: array}`` dict with
            a leading cycle axis (as :meth:`Recorder.as_dict`), or a :class:`Recorder`.
        out_png: the image to write.
        channels: names of further channels to draw.
        title: a title over the figure.
        dpi: resolution of the image.

    Returns:
        the path of the written image.

    Raises:
        ModuleNotFoundError: matplotlib is not installed.
        UnknownNameError: a name in ``channels`` is not in the run.
        InvalidValueError: there is nothing to plot, or the arrays do not share one length.
    """
    Figure, FigureCanvasAgg = _import_matplotlib()
    data = load_run_data(run)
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

    # one (ylabel, [(line label, (n, k) rows)]) per panel
    panels: list[tuple[str, list[tuple[str, np.ndarray]]]] = []
    errors = [k for k in data if k.startswith("error/")]
    if errors:
        lines = []
        for name in errors:
            rows = _rows(data[name], n, name)
            if rows.shape[1] == 1:
                lines.append((name[len("error/") :], rows))
            else:
                lines.append(
                    (name[len("error/") :] + " ‖e‖", np.linalg.norm(rows, axis=1)[:, None])
                )
        panels.append(("task error", lines))
    if "tau" in data and "tau" not in extra:
        panels.append(("τ [N·m]", [("tau", _rows(data["tau"], n, "tau"))]))
    timings = sorted((k for k in data if k.startswith("time/")), key=lambda k: k != "time/solve")
    if timings:
        lines = [(k[len("time/") :], 1e3 * _rows(data[k], n, k)) for k in timings]
        panels.append(("time [ms]", lines))
    for name in extra:
        if name.startswith(("error/", "time/")):
            continue  # already drawn above
        panels.append((name, [(name, _rows(data[name], n, name))]))
    if not panels:
        raise InvalidValueError(
            "nothing to plot: the run has no 'error/...', 'tau' or 'time/...' channel and no "
            f"channels were named; it has {sorted(data)}"
        )

    height = 1.0 + 2.4 * len(panels)  # inches; fixed margins (no layout engine: one draw)
    fig = Figure(figsize=(10.0, height))
    FigureCanvasAgg(fig)
    top = 1.0 - (0.55 if title else 0.25) / height
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.6 / height, top=top, hspace=0.12)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (ylabel, lines) in zip(axes, panels, strict=True):
        count = 0
        for label, rows in lines:
            k = rows.shape[1]
            for j in range(k):
                ax.plot(x, rows[:, j], linewidth=1.0, label=label if k == 1 else f"{label}[{j}]")
            count += k
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if 1 < count <= _MAX_LEGEND or (count == 1 and len(lines) == 1 and ylabel != lines[0][0]):
            ax.legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel(xlabel)
    if title:
        fig.suptitle(title)
    out = Path(out_png)
    fig.savefig(out, dpi=dpi)
    return out
