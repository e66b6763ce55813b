"""Row stacks: the rows of several tasks in one preallocated matrix.

Each task writes its rows into a view of the stack (see :meth:`Task.attach`), so a whole
group of tasks becomes a single least-squares term ``0.5 || A x_B - r ||^2_W`` without any
per-cycle concatenation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ..tasks.base import Task

__all__ = ["RowStack"]


class RowStack:
    """The stacked rows ``A`` (k x cols), targets ``r`` and weights ``w`` of ``tasks``."""

    def __init__(self, tasks: Sequence[Task], cols: int) -> None:
        self.tasks = list(tasks)
        k = sum(t.dim for t in self.tasks)
        self.A = np.zeros((k, cols))
        self.r = np.zeros(k)
        self.w = np.zeros(k)
        self.rows: dict[str, slice] = {}
        self._H = np.zeros((0, 0))
        self._g = np.zeros(0)
        start = 0
        for t in self.tasks:
            rows = slice(start, start + t.dim)
            t.attach(self.A[rows], self.r[rows], self.w[rows])
            self.rows[t.name] = rows
            start += t.dim

    @property
    def size(self) -> int:
        """Number of rows."""
        return self.A.shape[0]

    def normal_equations(self, reg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """``(A^T W A + reg I, -A^T W r)``: the cost ``0.5 x^T H x + g^T x`` of the stack.

        The arrays are buffers of the stack, overwritten by the next call. Zero entries of
        ``A`` are skipped, so selection rows (posture tasks) cost one update of ``H`` each.
        """
        n = self.A.shape[1]
        if self._H.shape[0] != n:
            self._H = np.zeros((n, n))
            self._g = np.zeros(n)
        _normal_equations(self.A, self.w, self.r, reg, self._H, self._g)
        return self._H, self._g


@njit(cache=True, fastmath={"reassoc", "contract"})
def _normal_equations(
    A: np.ndarray, w: np.ndarray, r: np.ndarray, reg: float, H: np.ndarray, g: np.ndarray
) -> None:
    """``H = A^T diag(w) A + reg I`` and ``g = -A^T diag(w) r``, row by row of ``A``."""
    k, n = A.shape
    H[:, :] = 0.0
    g[:] = 0.0
    for p in range(k):
        wp = w[p]
        rp = r[p]
        for i in range(n):
            a = A[p, i] * wp
            if a != 0.0:
                for j in range(n):
                    H[i, j] += a * A[p, j]
                g[i] -= a * rp
    for i in range(n):
        H[i, i] += reg
