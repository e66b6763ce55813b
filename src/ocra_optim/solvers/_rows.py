"""Stacking two-sided constraints into one-sided rows, in preallocated buffers.

Backends such as quadprog (``M x >= d``) or the generic ``G x <= h`` form only know one-sided
inequalities. :class:`OneSidedRows` turns

    A x = b,   l <= C x <= u,   lb <= x <= ub

into the rows of one matrix ``M`` and one vector ``d`` (``M x >= d`` or ``M x <= d``,
:attr:`OneSidedRows.sense`), keeping only the finite sides: a row with ``l = -inf`` has no
lower row, a variable with ``ub = +inf`` no upper bound row. The layout (which rows exist)
depends on the dimensions and on which entries are infinite; it is rebuilt only when one of
those changes, otherwise the buffers are refilled in place.

Row order: ``[equalities (optional) | lower sides of C | upper sides of C | lower bounds |
upper bounds]``.
"""

from __future__ import annotations

import numpy as np

from ..problem import QPProblem

__all__ = ["OneSidedRows"]

_INF = np.inf


class OneSidedRows:
    """One-sided rows for ``l <= C x <= u`` (and optionally ``A x = b`` and bounds).

    Args:
        sense: ``">="`` (rows ``M x >= d``) or ``"<="`` (rows ``M x <= d``).
        with_equalities: put ``A x = b`` first, as ``n_eq`` rows ``A x = b`` (same sign).
        with_bounds: turn the finite entries of ``lb``/``ub`` into rows.

    Attributes:
        M: the stacked rows, shape ``(m, n)``, C-contiguous (``M.T`` is Fortran-contiguous).
        d: the right-hand sides, shape ``(m,)``.
        n_eq: how many of the first rows are equalities.
    """

    def __init__(self, sense: str, *, with_equalities: bool, with_bounds: bool) -> None:
        if sense not in (">=", "<="):
            raise ValueError(f"sense: expected '>=' or '<=', got {sense!r}")
        self.sense = sense
        self.with_equalities = with_equalities
        self.with_bounds = with_bounds
        self.M = np.zeros((0, 0))
        self.d = np.zeros(0)
        self.n_eq = 0
        self._dims: tuple[int, int, int, bool, bool] | None = None
        self._masks = np.zeros(0, dtype=bool)
        self._pattern: bytes | None = None
        self._sides: list[tuple[str, int]] = []
        # One block per side: (side, first row, row count, indices or None for "all")
        self._blocks: list[tuple[str, int, int, np.ndarray | None]] = []

    @property
    def m(self) -> int:
        """Number of stacked rows."""
        return self.M.shape[0]

    def reset(self) -> None:
        """Forget the layout (the next :meth:`fill` rebuilds it)."""
        self._dims = None

    def fill(self, p: QPProblem) -> bool:
        """Refill ``M`` and ``d`` from ``p``; return True when the layout was rebuilt."""
        n, n_in = p.n, p.n_in
        has_lb = self.with_bounds and p.lb is not None
        has_ub = self.with_bounds and p.ub is not None
        dims = (n, p.n_eq, n_in, has_lb, has_ub)
        if dims != self._dims:
            self._dims = dims
            self._sides = [("l", n_in), ("u", n_in)]
            if has_lb:
                self._sides.append(("lb", n))
            if has_ub:
                self._sides.append(("ub", n))
            self._masks = np.zeros(sum(size for _, size in self._sides), dtype=bool)
            self._pattern = None
        # Which sides are finite. A lower side of +inf is kept: it is an impossible row, and
        # the backend will say so (the screening in QPSolver.solve reports it first).
        off = 0
        for side, size in self._sides:
            vec = getattr(p, side)
            out = self._masks[off:off + size]
            if side[0] == "l":
                np.greater(vec, -_INF, out=out)
            else:
                np.less(vec, _INF, out=out)
            off += size
        pattern = self._masks.tobytes()
        rebuilt = pattern != self._pattern
        if rebuilt:
            self._build(p)
            self._pattern = pattern
        self._refill(p)
        return rebuilt

    def _positive(self, side: str) -> bool:
        """Whether ``side``'s rows keep their sign: lower sides in ``>=``, upper in ``<=``."""
        return (side[0] == "l") == (self.sense == ">=")

    def _build(self, p: QPProblem) -> None:
        n = p.n
        self.n_eq = p.n_eq if self.with_equalities else 0
        row = self.n_eq
        self._blocks = []
        off = 0
        for side, size in self._sides:
            mask = self._masks[off:off + size]
            off += size
            count = int(np.count_nonzero(mask))
            idx = None if count == size else np.flatnonzero(mask)
            self._blocks.append((side, row, count, idx))
            row += count
        self.M = np.zeros((row, n))
        self.d = np.zeros(row)
        # Bound rows are constant: +1 or -1 on the bounded variable.
        for side, start, count, idx in self._blocks:
            if side in ("lb", "ub") and count:
                cols = np.arange(n) if idx is None else idx
                self.M[start + np.arange(count), cols] = 1.0 if self._positive(side) else -1.0

    def duals(self, mult: np.ndarray, p: QPProblem, y: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``(y, z, z_box)`` over ``p`` (signs of :class:`~ocra_optim.QPSolution`) from the
        nonnegative multipliers ``mult`` of the stacked rows (one per row of :attr:`M`).

        For ``>=`` rows (stationarity ``H x + g - M^T mult = 0``) and for ``<=`` rows
        (``H x + g + M^T mult = 0``) alike, a lower side's multiplier is ``-mult`` and an
        upper side's ``+mult``; an equality's is ``-mult`` (``>=``) or ``+mult`` (``<=``).
        ``y``: the equalities' multipliers when the backend gives them apart.
        """
        if self.n_eq:
            y = -mult[: self.n_eq] if self.sense == ">=" else mult[: self.n_eq].copy()
        elif y is None:
            y = np.zeros(p.n_eq)
        z = np.zeros(p.n_in)
        z_box = np.zeros(p.n) if (p.lb is not None or p.ub is not None) else None
        for side, start, count, idx in self._blocks:
            if not count:
                continue
            sign = -1.0 if side[0] == "l" else 1.0
            target = z if side in ("l", "u") else z_box
            if target is not None:
                _signed(mult[start:start + count], target, idx, sign)
        return y, z, z_box

    def _refill(self, p: QPProblem) -> None:
        if self.n_eq:
            np.copyto(self.M[:self.n_eq], p.A)
            np.copyto(self.d[:self.n_eq], p.b)
        for side, start, count, idx in self._blocks:
            if not count:
                continue
            positive = self._positive(side)
            rhs = self.d[start:start + count]
            _take(getattr(p, side), idx, rhs, positive)
            if side in ("l", "u"):
                _take(p.C, idx, self.M[start:start + count], positive)


def _signed(mult: np.ndarray, out: np.ndarray, idx: np.ndarray | None, sign: float) -> None:
    if idx is None:
        out += sign * mult
    else:
        out[idx] += sign * mult


def _take(src: np.ndarray, idx: np.ndarray | None, out: np.ndarray, positive: bool) -> None:
    """``out = +-src[idx]`` (all rows when ``idx`` is None), without temporaries."""
    if idx is None:
        if positive:
            np.copyto(out, src)
        else:
            np.negative(src, out=out)
        return
    np.take(src, idx, axis=0, out=out, mode="clip")
    if not positive:
        np.negative(out, out=out)
