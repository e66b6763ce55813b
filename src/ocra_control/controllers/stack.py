"""Row stacks: the rows of several tasks in one preallocated matrix.

Each task writes its rows into a view of the stack (see :meth:`Task.attach`), so a whole
group of tasks becomes a single least-squares term ``0.5 || A x_B - r ||^2_W`` without any
per-cycle concatenation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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
        """``(A^T W A + reg I, -A^T W r)``: the cost ``0.5 x^T H x + g^T x`` of the stack."""
        WAt = self.A.T * self.w  # A^T W: one product for H, one for g
        H = WAt.dot(self.A)
        if reg:
            H.ravel()[:: H.shape[0] + 1] += reg  # H is fresh and contiguous: ravel is a view
        g = WAt.dot(self.r)
        np.negative(g, out=g)
        return H, g
