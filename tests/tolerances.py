"""Comparisons whose tolerance follows the magnitudes involved (see docs/conventions.md).

Rounding grows with the numbers: two computations of a residual of ~1000 that agree to the
last few bits differ by ~1e-12 * 1000 on one CPU and by 1e3 times that on another (other
BLAS kernels, another summation order, an ill-conditioned nullspace in between). An absolute
tolerance such as ``atol=1e-8`` therefore holds on one machine and fails on the next;
``assert_close`` scales it by the largest magnitude compared.
"""

from __future__ import annotations

import numpy as np


def scale_of(*arrays: object) -> float:
    """``max(1, largest |entry|)`` over ``arrays``."""
    out = 1.0
    for a in arrays:
        arr = np.asarray(a, dtype=float)
        if arr.size:
            out = max(out, float(np.abs(arr).max()))
    return out


def assert_close(actual: object, desired: object, rtol: float, err_msg: str = "") -> None:
    """``|actual - desired| <= rtol * max(1, |actual|_inf, |desired|_inf)`` entry-wise."""
    atol = rtol * scale_of(actual, desired)
    np.testing.assert_allclose(actual, desired, rtol=0, atol=atol, err_msg=err_msg)
