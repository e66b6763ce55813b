"""Array argument checks: every public function that takes arrays goes through these.

They turn anything array-like into a float ``numpy`` array of the expected shape, or raise a
:class:`~ocra_utils.errors.ShapeError` / :class:`~ocra_utils.errors.InvalidValueError` that
names the argument, the shape that came and the shape that was expected.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .errors import InvalidValueError, ShapeError

__all__ = ["as_flag", "as_matrix", "as_scalar", "as_vector", "broadcast_vector",
           "check_nonnegative"]


def as_vector(
    value: npt.ArrayLike, size: int | None, name: str, *, finite: bool = True
) -> np.ndarray:
    """Return ``value`` as a 1-D float array of length ``size`` (any length if ``None``)."""
    if type(value) is np.ndarray and value.dtype == np.float64:
        arr = value  # fast path for the control loop: no conversion
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"{name}: expected a vector of {size} numbers, got {value!r}") from exc
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D vector"
        raise ShapeError(f"{name}: expected shape {want}, got shape {arr.shape}")
    # one dot product decides the common case (NaN and inf propagate through it; the rare
    # overflow of a huge finite vector falls through to the exact test)
    if finite and not math.isfinite(arr.dot(arr)) and not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr))[:5].tolist()
        raise InvalidValueError(f"{name}: expected finite values, got NaN/inf at indices {bad}")
    return arr


def as_scalar(value: object, name: str, *, allow_inf: bool = False) -> float:
    """``value`` as one float (a Python or numpy real number, not a bool, a string or an
    array); NaN always refused, infinities only with ``allow_inf``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                      np.floating)):
        raise InvalidValueError(f"{name}: expected a number, got {value!r:.80}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise InvalidValueError(f"{name}: expected a {'non-NaN' if allow_inf else 'finite'} "
                                f"number, got {x}")
    return x


def as_flag(value: object, name: str) -> bool:
    """``value`` as a bool: ``True`` or ``False`` (Python or numpy), nothing that merely
    has a truth value (``1``, ``"no"``, an array)."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidValueError(f"{name}: expected True or False, got {value!r:.80}")
    return bool(value)


def _floats(value: npt.ArrayLike, expected: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ShapeError(f"{expected}, got {value!r:.80}") from None


def as_floats(value: npt.ArrayLike, name: str) -> np.ndarray:
    """``value`` as a float array of any shape; what is not numbers raises
    :class:`~ocra_utils.ShapeError` (not numpy's ``ValueError``/``TypeError``)."""
    return _floats(value, f"{name}: expected numbers")


def broadcast_vector(
    value: npt.ArrayLike, size: int, name: str, *, nonnegative: bool = False
) -> np.ndarray:
    """Return a scalar or a length-``size`` vector as a length-``size`` float vector."""
    arr = _floats(value, f"{name}: expected a number or {size} numbers")
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    arr = as_vector(arr, size, name)
    if nonnegative:
        check_nonnegative(arr, name)
    return arr.copy()


def as_matrix(value: npt.ArrayLike, shape: tuple[int | None, int | None], name: str) -> np.ndarray:
    """Return ``value`` as a 2-D float array whose shape matches ``shape`` (``None`` = any)."""
    arr = _floats(value, f"{name}: expected a matrix of shape {shape}")
    ok = arr.ndim == 2 and all(s is None or s == a for s, a in zip(shape, arr.shape, strict=True))
    if not ok:
        raise ShapeError(f"{name}: expected shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidValueError(f"{name}: expected finite values, got NaN/inf")
    return arr


def check_nonnegative(value: npt.ArrayLike, name: str) -> None:
    """Raise :class:`InvalidValueError` unless every entry of ``value`` is finite and >= 0."""
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InvalidValueError(f"{name}: expected non-negative finite values, got {arr.tolist()}")
