"""Variables laid out in one vector, and dense QP assembly into preallocated buffers.

A controller's unknowns come in named *blocks* (``dv``, ``tau``, ``f``...). A *formulation*
chooses the decision vector ``x`` and says how every block depends on it, affinely:

.. math:: x_B = T_B x + t_B

A block that is a slice of ``x`` (``T_B`` a column selection, ``t_B = 0``) is a
:class:`BlockMap` with ``T=None``: terms on it are copied into columns instead of multiplied.
A block eliminated by the formulation (the accelerations of the reduced formulation,
``dv = M^{-1}(S^T tau + J_c^T f - h)``) carries a dense ``T`` and ``t``.

:class:`QPAssembler` then turns terms written on blocks into the :class:`~ocra_optim.QPProblem`
over ``x``:

* weighted least squares ``0.5 || A x_B - r ||^2_W`` adds ``M^T W M`` to ``H`` and
  ``-M^T W (r - A t_B)`` to ``g``, with ``M = A T_B``;
* equalities ``A x_B = b`` and two-sided inequalities ``l <= C x_B <= u`` become rows over ``x``;
* bounds ``lb <= x_B <= ub`` on a slice block become bounds on ``x``; on a mapped block they
  become inequality rows.

Buffers grow when a cycle needs more rows than the last and are reused otherwise, so the
steady-state cycle allocates no QP-sized arrays. Rows written on a slice block are zero
outside the block; when a cycle writes the same rows on the same columns as the cycle
before, those zeros are still in place and are not written again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocra_utils import ShapeError, UnknownNameError

from .problem import QPProblem

__all__ = ["BlockMap", "QPAssembler", "VariableLayout"]


class VariableLayout:
    """Named blocks laid out one after the other in one vector."""

    def __init__(self, blocks: dict[str, int] | list[tuple[str, int]]) -> None:
        items = list(blocks.items()) if isinstance(blocks, dict) else list(blocks)
        self.slices: dict[str, slice] = {}
        start = 0
        for name, size in items:
            if size < 0:
                raise ShapeError(f"block {name!r}: expected a size >= 0, got {size}")
            self.slices[name] = slice(start, start + size)
            start += size
        self.size = start

    def __getitem__(self, name: str) -> slice:
        try:
            return self.slices[name]
        except KeyError:
            raise UnknownNameError(name, self.slices, "in the variable layout") from None

    def __contains__(self, name: str) -> bool:
        return name in self.slices

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={s.stop - s.start}" for k, s in self.slices.items())
        return f"VariableLayout({inner}; n={self.size})"


@dataclass
class BlockMap:
    """How one block depends on the decision vector: ``x_B = T x + t``, or a slice of ``x``."""

    size: int
    columns: slice | None = None  # set when the block is the slice x[columns]
    T: np.ndarray | None = None  # (size, n) when mapped
    t: np.ndarray | None = None  # (size,) when mapped
    #: optional ``[T | t]`` as one ``(size, n + 1)`` array (``T`` and ``t`` its views): terms
    #: on the block then map ``T`` and ``t`` with one product instead of two
    Tt: np.ndarray | None = None

    @property
    def is_slice(self) -> bool:
        """True when the block is a plain slice of ``x``."""
        return self.columns is not None

    @classmethod
    def slice_of(cls, columns: slice) -> BlockMap:
        """A block that is ``x[columns]``."""
        return cls(size=columns.stop - columns.start, columns=columns)

    @classmethod
    def mapped(cls, T: np.ndarray, t: np.ndarray, Tt: np.ndarray | None = None) -> BlockMap:
        """A block that is ``T x + t`` (arrays are referenced, not copied).

        ``Tt``, if given, is ``[T | t]`` with ``T`` and ``t`` its views.
        """
        _check_Tt(T, t, Tt)
        return cls(size=T.shape[0], T=T, t=t, Tt=Tt)

    def value(self, x: np.ndarray) -> np.ndarray:
        """The block's value at ``x``."""
        if self.columns is not None:
            return x[self.columns]
        T = self.T
        assert T is not None and self.t is not None
        out = T.dot(x)
        out += self.t
        return out


def _check_Tt(T: np.ndarray, t: np.ndarray, Tt: np.ndarray | None) -> None:
    if Tt is not None and not (
        Tt.shape == (T.shape[0], T.shape[1] + 1)
        and np.shares_memory(Tt[:, :-1], T) and np.shares_memory(Tt[:, -1], t)
    ):
        raise ShapeError("BlockMap: Tt must be [T | t] with T and t its views")


def _is_scalar(value: object) -> bool:
    """``np.ndim(value) == 0``, without the cost of ``np.ndim`` for the common cases."""
    if isinstance(value, np.ndarray):
        return value.ndim == 0
    if isinstance(value, (list, tuple)):
        return np.ndim(value) == 0
    return True


def _shift(c: slice, indices: np.ndarray | slice | None, size: int) -> slice | np.ndarray:
    """The columns of ``x`` that rows ``indices`` of the slice block ``x[c]`` are."""
    if indices is None:
        return c
    if isinstance(indices, slice):
        start, stop, step = indices.indices(size)
        if step == 1:
            return slice(c.start + start, c.start + stop)
        return c.start + np.arange(start, stop, step)
    return c.start + np.asarray(indices)


class QPAssembler:
    """Accumulates costs, equalities, inequalities and bounds into one :class:`QPProblem`.

    Usage per cycle: :meth:`begin`, then any number of ``add_*`` calls, then :meth:`problem`.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.H = np.zeros((n, n))
        self.g = np.zeros(n)
        self.lb = np.full(n, -np.inf)
        self.ub = np.full(n, np.inf)
        self._A = np.zeros((0, n))
        self._b = np.zeros(0)
        self._C = np.zeros((0, n))
        self._l = np.zeros(0)
        self._u = np.zeros(0)
        self.n_eq = 0
        self.n_in = 0
        self._has_bounds = False
        # (rows, columns) written on slice blocks, this cycle and the previous one
        self._eq_writes: list[tuple[int, int, int, int]] = []
        self._in_writes: list[tuple[int, int, int, int]] = []
        self._eq_prev: list[tuple[int, int, int, int]] = []
        self._in_prev: list[tuple[int, int, int, int]] = []
        self._problem: QPProblem | None = None

    # -------------------------------------------------------------- buffers
    def begin(self, eq_capacity: int = 0, in_capacity: int = 0) -> None:
        """Start a new cycle: zero the cost, drop all rows and bounds, reserve row capacity."""
        self.H.fill(0.0)
        self.g.fill(0.0)
        self.n_eq = 0
        self.n_in = 0
        self._eq_prev, self._eq_writes = self._eq_writes, []
        self._in_prev, self._in_writes = self._in_writes, []
        if self._has_bounds:
            self.lb.fill(-np.inf)
            self.ub.fill(np.inf)
            self._has_bounds = False
        self._reserve_eq(eq_capacity)
        self._reserve_in(in_capacity)

    def _reserve_eq(self, rows: int) -> None:
        if rows > self._A.shape[0]:
            cap = max(rows, 2 * self._A.shape[0])
            A = np.zeros((cap, self.n))
            b = np.zeros(cap)
            A[: self.n_eq] = self._A[: self.n_eq]
            b[: self.n_eq] = self._b[: self.n_eq]
            self._A, self._b = A, b
            self._eq_prev = []

    def _reserve_in(self, rows: int) -> None:
        if rows > self._C.shape[0]:
            cap = max(rows, 2 * self._C.shape[0])
            C = np.zeros((cap, self.n))
            lo = np.zeros(cap)
            up = np.zeros(cap)
            C[: self.n_in] = self._C[: self.n_in]
            lo[: self.n_in] = self._l[: self.n_in]
            up[: self.n_in] = self._u[: self.n_in]
            self._C, self._l, self._u = C, lo, up
            self._in_prev = []

    # -------------------------------------------------------------- terms
    def add_cost(self, block: BlockMap, H_B: np.ndarray, g_B: np.ndarray) -> None:
        """Add ``0.5 x_B^T H_B x_B + g_B^T x_B`` (``H_B`` symmetric) to the cost."""
        if block.columns is not None:
            c = block.columns
            self.H[c, c] += H_B
            self.g[c] += g_B
            return
        T, t, Tt = block.T, block.t, block.Tt
        if Tt is not None:
            # [T^T H_B T; (H_B t + g_B)^T T] = [H_B T | H_B t + g_B]^T T: two products, and a
            # result whose rows (not columns) are the Hessian and the gradient terms
            HT = H_B.dot(Tt)
            HT[:, -1] += g_B
            Q = HT.T.dot(T)
            self.H += Q[:-1]
            self.g += Q[-1]
        else:
            HT = H_B.dot(T)
            self.H += T.T.dot(HT)
            Ht = H_B.dot(t)
            Ht += g_B
            self.g += T.T.dot(Ht)

    def add_least_squares(
        self, block: BlockMap, A: np.ndarray, r: np.ndarray, w: np.ndarray | float
    ) -> None:
        """Add ``0.5 || A x_B - r ||^2_W`` with ``W = diag(w)`` (``w`` scalar or per row)."""
        WAt = A.T * w  # (A^T W), one product for H and g
        g = WAt.dot(r)
        np.negative(g, out=g)
        self.add_cost(block, WAt.dot(A), g)

    def add_diagonal_cost(self, block: BlockMap, weight: np.ndarray | float) -> None:
        """Add the regularisation ``0.5 x_B^T diag(weight) x_B``."""
        if block.columns is not None:
            self._add_to_diagonal(block.columns, weight)
            return
        T, t, Tt = block.T, block.t, block.Tt
        assert T is not None and t is not None
        WT = T * weight if _is_scalar(weight) else T * np.asarray(weight)[:, None]
        if Tt is not None:
            # [T | t]^T W T = [T^T W T; t^T W T]: the Hessian term and the gradient term
            Q = Tt.T.dot(WT)
            self.H += Q[:-1]
            self.g += Q[-1]
        else:
            self.H += T.T.dot(WT)
            self.g += WT.T.dot(t)

    def _add_to_diagonal(self, c: slice, weight: np.ndarray | float) -> None:
        n1 = self.n + 1
        diag = self.H.reshape(-1)[c.start * n1 : c.stop * n1 : n1]
        diag += weight

    def add_equality(self, block: BlockMap | None, A: np.ndarray, b: np.ndarray) -> slice:
        """Add rows ``A x_B = b`` (``block=None``: ``A`` is over ``x``); returns their rows."""
        k = A.shape[0]
        self._reserve_eq(self.n_eq + k)
        rows = slice(self.n_eq, self.n_eq + k)
        if block is None:
            self._A[rows] = A
            self._b[rows] = b
        elif block.columns is not None:
            self._write_on_slice(self._A, self._eq_writes, self._eq_prev, rows, block.columns, A)
            self._b[rows] = b
        else:
            shift = self._mapped_rows(block, A, self._A[rows])
            np.subtract(b, shift, out=self._b[rows])
        self.n_eq += k
        return rows

    @staticmethod
    def _mapped_rows(block: BlockMap, A: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out = A T_B`` over ``x`` for a mapped block; returns ``A t_B``."""
        T, t = block.T, block.t
        assert T is not None and t is not None
        if type(A) is not np.ndarray:
            A = np.asarray(A, dtype=float)
        A.dot(T, out=out)
        return A.dot(t)

    @staticmethod
    def _write_on_slice(
        M: np.ndarray, writes: list[tuple[int, int, int, int]],
        prev: list[tuple[int, int, int, int]], rows: slice, cols: slice, block: np.ndarray,
    ) -> None:
        key = (rows.start, rows.stop, cols.start, cols.stop)
        if len(prev) <= len(writes) or prev[len(writes)] != key:
            M[rows] = 0.0  # the rows held something else last cycle
        writes.append(key)
        M[rows, cols] = block

    def equality_rows(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Reserve ``k`` zeroed equality rows over ``x`` and return views to fill in place."""
        self._reserve_eq(self.n_eq + k)
        rows = slice(self.n_eq, self.n_eq + k)
        self._A[rows] = 0.0
        self.n_eq += k
        return self._A[rows], self._b[rows]

    def add_inequality(
        self, block: BlockMap | None, C: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> slice:
        """Add rows ``lower <= C x_B <= upper`` (infinite sides allowed). Returns their rows."""
        k = C.shape[0]
        self._reserve_in(self.n_in + k)
        rows = slice(self.n_in, self.n_in + k)
        if block is None:
            self._C[rows] = C
            self._l[rows] = lower
            self._u[rows] = upper
        elif block.columns is not None:
            self._write_on_slice(self._C, self._in_writes, self._in_prev, rows, block.columns, C)
            self._l[rows] = lower
            self._u[rows] = upper
        else:
            shift = self._mapped_rows(block, C, self._C[rows])
            np.subtract(lower, shift, out=self._l[rows])
            np.subtract(upper, shift, out=self._u[rows])
        self.n_in += k
        return rows

    def add_bounds(
        self, block: BlockMap, lower: np.ndarray, upper: np.ndarray,
        indices: np.ndarray | slice | None = None,
    ) -> None:
        """Bound ``lower <= x_B[indices] <= upper``; on a mapped block this adds rows instead."""
        if block.columns is not None:
            self._bound_x(_shift(block.columns, indices, block.size), lower, upper)
            return
        T, t = block.T, block.t
        assert T is not None and t is not None
        if indices is not None:
            T, t = T[indices], t[indices]
        self._bound_rows(T, t, lower, upper)

    def _bound_x(self, sel: slice | np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        if isinstance(sel, slice):  # views: tighten in place
            np.maximum(self.lb[sel], lower, out=self.lb[sel])
            np.minimum(self.ub[sel], upper, out=self.ub[sel])
        else:
            self.lb[sel] = np.maximum(self.lb[sel], lower)
            self.ub[sel] = np.minimum(self.ub[sel], upper)
        self._has_bounds = True

    def _bound_rows(
        self, T: np.ndarray, t: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> None:
        k = T.shape[0]
        self._reserve_in(self.n_in + k)
        rows = slice(self.n_in, self.n_in + k)
        self._C[rows] = T
        np.subtract(lower, t, out=self._l[rows])
        np.subtract(upper, t, out=self._u[rows])
        self.n_in += k

    # -------------------------------------------------------------- result
    def problem(self) -> QPProblem:
        """The assembled problem; its arrays are views of this assembler's buffers.

        The same object is returned while the row counts and the use of bounds stay the
        same, so solvers can recognise a problem whose structure did not change.
        """
        p = self._problem
        bounded = self._has_bounds
        if (
            p is None or p.A.base is not self._A or p.C.base is not self._C
            or p.n_eq != self.n_eq or p.n_in != self.n_in or (p.lb is not None) != bounded
        ):
            p = QPProblem(
                H=self.H,
                g=self.g,
                A=self._A[: self.n_eq],
                b=self._b[: self.n_eq],
                C=self._C[: self.n_in],
                l=self._l[: self.n_in],
                u=self._u[: self.n_in],
                lb=self.lb if bounded else None,
                ub=self.ub if bounded else None,
            )
            self._problem = p
        return p
