"""A per-cycle telemetry recorder: named scalars and arrays, one row per control cycle.

::

    rec = Recorder(meta={"robot": "icub", "dt": 0.001})
    for k in range(n):
        ...
        rec.record(t=k * dt, tau=result.tau, **{"error/com": e_com, "time/solve": t_solve})
    rec.save("run.npz")
    data = Recorder.load("run.npz")      # {"t": (n,), "tau": (n, 32), ...}, data.meta

Each channel is stored as ``float64`` in a preallocated buffer with a leading cycle axis;
its per-cycle shape is fixed by the first value it receives. Buffers grow by doubling, so
recording one cycle costs one array copy per channel (no Python lists, no reallocation
except on the rare doublings). A channel that is not given in some cycle holds NaN for that
cycle, including the cycles before it first appeared: tasks may come and go during a run.

The ``.npz`` file holds one array per channel (keys are the channel names, ``"t"`` included)
and one more entry, ``"__meta__"``, a JSON string
``{"format": "ocra-telemetry/1", "channels": [...], "cycles": n, "meta": {...}}``. It is read
back without pickle.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import InvalidValueError, ShapeError, UnknownNameError

__all__ = ["META_KEY", "Recorder", "RunData"]

META_KEY = "__meta__"
FORMAT = "ocra-telemetry/1"
_DEFAULT_CAPACITY = 1024


class RunData(dict):
    """What :meth:`Recorder.load` returns: ``{channel name: array}`` plus two attributes.

    Attributes:
        meta: the free-form ``meta`` dict given to the :class:`Recorder`.
        channels: the channel names, in the order they were first recorded (``"t"`` first).
    """

    def __init__(
        self, arrays: Mapping[str, np.ndarray], meta: dict[str, Any], channels: list[str]
    ) -> None:
        super().__init__(arrays)
        self.meta = meta
        self.channels = channels


class Recorder:
    """Record named scalars/arrays once per control cycle, then save them to ``.npz``.

    Args:
        capacity: number of cycles preallocated up front (default 1024). Recording more is
            fine: the buffers double in size when full. Give the expected run length to
            avoid any reallocation.
        meta: free-form JSON-serializable description of the run (robot, controller
            settings, git revision...), stored with the data.

    Raises:
        InvalidValueError: ``capacity`` is not a positive integer, or ``meta`` cannot be
            written as JSON.
    """

    def __init__(self, capacity: int | None = None, meta: Mapping[str, Any] | None = None) -> None:
        cap = _DEFAULT_CAPACITY if capacity is None else capacity
        if isinstance(cap, bool) or not isinstance(cap, (int, np.integer)) or cap < 1:
            raise InvalidValueError(
                f"capacity: expected a positive integer number of cycles, got {capacity!r}"
            )
        self._capacity = int(cap)
        self.meta: dict[str, Any] = dict(meta or {})
        try:
            json.dumps(self.meta)
        except (TypeError, ValueError) as exc:
            raise InvalidValueError(f"meta: expected a JSON-serializable dict ({exc})") from exc
        self._n = 0
        self._buffers: dict[str, np.ndarray] = {"t": np.full(self._capacity, np.nan)}
        self._shapes: dict[str, tuple[int, ...]] = {"t": ()}

    # ------------------------------------------------------------------ recording

    def record(self, t: float, **channels: npt.ArrayLike) -> None:
        """Append one cycle: the time ``t`` (seconds) and any named scalars/arrays.

        Names may contain ``/`` (``rec.record(t=t, **{"error/com": e})``); ``"t"`` is the
        time. The first value of a channel fixes its shape for the rest of the run.

        Raises:
            ShapeError: a channel's value does not have the shape fixed by its first value
                (the message names the channel), or is not numeric.
            InvalidValueError: ``t`` is not a number, or a channel is named ``"__meta__"``.

        A failed call records nothing: the cycle is not counted.
        """
        n = self._n
        if n == self._capacity:
            self._grow()
        try:
            self._write(n, t, channels)
        except Exception:
            for buf in self._buffers.values():  # leave no half-written cycle behind
                buf[n] = np.nan
            raise
        self._n = n + 1

    def _write(self, n: int, t: float, channels: dict[str, npt.ArrayLike]) -> None:
        buffers = self._buffers
        try:
            buffers["t"][n] = t
        except (TypeError, ValueError) as exc:
            raise InvalidValueError(f"t: expected a time in seconds, got {t!r}") from exc
        shapes = self._shapes
        for name, value in channels.items():
            buf = buffers.get(name)
            if buf is None:
                buf = self._add_channel(name, value)
            cls = type(value)  # fast paths: plain floats and float/int arrays of the right shape
            if cls is float:
                if buf.ndim == 1:
                    buf[n] = value
                    continue
            elif cls is np.ndarray and value.shape == shapes[name] and value.dtype.kind in "fiub":
                buf[n] = value
                continue
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ShapeError(
                    f"channel {name!r}: expected numbers of shape {shapes[name]}, got {value!r}"
                ) from exc
            if arr.shape != shapes[name]:
                raise ShapeError(
                    f"channel {name!r}: expected shape {shapes[name]} (fixed by its first "
                    f"record), got shape {arr.shape} at cycle {n}"
                )
            buf[n] = arr

    def _add_channel(self, name: str, value: npt.ArrayLike) -> np.ndarray:
        if name == META_KEY:
            raise InvalidValueError(f"channel {name!r}: this name is reserved for the metadata")
        try:
            shape = np.asarray(value, dtype=float).shape
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"channel {name!r}: expected numbers, got {value!r}") from exc
        buf = np.full((self._capacity, *shape), np.nan)
        self._buffers[name] = buf
        self._shapes[name] = shape
        return buf

    def _grow(self) -> None:
        self._capacity *= 2
        for name, old in self._buffers.items():
            new = np.full((self._capacity, *old.shape[1:]), np.nan)
            new[: self._n] = old[: self._n]
            self._buffers[name] = new

    def clear(self) -> None:
        """Forget every recorded cycle and channel (capacity and meta are kept)."""
        self._n = 0
        self._buffers = {"t": np.full(self._capacity, np.nan)}
        self._shapes = {"t": ()}

    # ------------------------------------------------------------------ reading

    def __len__(self) -> int:
        """Number of recorded cycles."""
        return self._n

    @property
    def capacity(self) -> int:
        """Number of cycles the buffers can hold before the next doubling."""
        return self._capacity

    @property
    def channels(self) -> list[str]:
        """Channel names in the order they first appeared, ``"t"`` first."""
        return list(self._buffers)

    def shape(self, name: str) -> tuple[int, ...]:
        """Per-cycle shape of channel ``name`` (``()`` for a scalar)."""
        try:
            return self._shapes[name]
        except KeyError:
            raise UnknownNameError(name, self._shapes, "among the recorded channels") from None

    def as_dict(self) -> dict[str, np.ndarray]:
        """Copies of the recorded data: ``{name: array of shape (cycles, *shape)}``."""
        n = self._n
        return {name: buf[:n].copy() for name, buf in self._buffers.items()}

    # ------------------------------------------------------------------ files

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the recorded cycles and the metadata to ``path`` as ``.npz`` (exactly that
        name: no suffix is added)."""
        arrays = self.as_dict()
        header = {"format": FORMAT, "channels": list(arrays), "cycles": self._n, "meta": self.meta}
        with open(path, "wb") as f:
            np.savez(f, **arrays, **{META_KEY: np.array(json.dumps(header))})

    @staticmethod
    def load(path: str | os.PathLike[str]) -> RunData:
        """Read a file written by :meth:`save`: ``{name: array}``, with ``.meta`` and
        ``.channels`` attributes (see :class:`RunData`). Files without the metadata entry
        (any ``.npz`` of arrays) load too, with empty ``meta``.

        Raises :class:`~ocra_utils.InvalidValueError` for a file that is not such an ``.npz``
        (and ``OSError`` for one that cannot be opened)."""
        try:
            npz = np.load(path, allow_pickle=False)
        except (ValueError, EOFError) as exc:  # not an .npz/.npy, or a pickle
            raise InvalidValueError(
                f"{os.fspath(path)}: expected a telemetry .npz file (Recorder.save), could "
                f"not read it ({exc})"
            ) from exc
        if not isinstance(npz, np.lib.npyio.NpzFile):
            raise InvalidValueError(
                f"{os.fspath(path)}: expected a telemetry .npz file (Recorder.save), got a "
                "single .npy array"
            )
        with npz:
            arrays = {key: npz[key] for key in npz.files if key != META_KEY}
            header: dict[str, Any] = {}
            if META_KEY in npz.files:
                try:
                    header = json.loads(str(npz[META_KEY]))
                except ValueError as exc:
                    raise InvalidValueError(
                        f"{os.fspath(path)}: the {META_KEY!r} entry is not valid JSON ({exc})"
                    ) from exc
        channels = [c for c in header.get("channels", []) if c in arrays]
        channels += [c for c in arrays if c not in channels]
        ordered = {c: arrays[c] for c in channels}
        return RunData(ordered, dict(header.get("meta", {})), channels)

    def __repr__(self) -> str:
        span = ""
        if self._n:
            t = self._buffers["t"]
            t0, t1 = float(t[0]), float(t[self._n - 1])
            if math.isfinite(t0) and math.isfinite(t1):
                span = f", t=[{t0:g}, {t1:g}] s"
        return f"Recorder({self._n} cycles, {len(self._buffers)} channels{span})"
