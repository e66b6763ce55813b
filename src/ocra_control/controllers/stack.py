"""Row stacks: the rows of several tasks in one preallocated matrix.

Each task computes its rows into storage it is given: :meth:`Task.attach` hands it a view
of the stack (its rows, and the columns of its block), so a whole group of tasks becomes a
single least-squares term ``0.5 || A x_B - r ||^2_W`` without any per-cycle concatenation.
A task whose rows cover only part of the block (a force task: the forces of its own
contact) gets the view of those columns; it knows no column offsets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numba import njit

from ..tasks.base import Task

__all__ = ["RowStack"]


class RowStack:
    """The stacked rows ``A`` (k x cols), targets ``r`` and weights ``w`` of ``tasks``.

    Args:
        tasks: the tasks, in row order.
        cols: the number of columns (the size of the block).
        columns: for tasks whose rows cover only some columns, ``{task name: slice}``;
            the task's ``A`` is then the view of those columns (the rest of its rows are 0).
    """

    def __init__(self, tasks: Sequence[Task], cols: int,
                 columns: Mapping[str, slice] | None = None) -> None:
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
            span = (columns or {}).get(t.name, slice(None))
            t.attach(self.A[rows, span], self.r[rows], self.w[rows])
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
