"""The dense quadratic program every controller hands to a solver.

.. math::

    \\min_x \\; \\tfrac12 x^T H x + g^T x
    \\quad \\text{s.t.} \\quad A x = b, \\quad l \\le C x \\le u, \\quad x_{lb} \\le x \\le x_{ub}

``l``/``u`` entries may be ``-inf``/``+inf`` for one-sided rows; ``lb``/``ub`` may be ``None``
(no bounds) or contain infinities. The arrays are owned by whoever builds the problem (the
controllers fill them in place every cycle); solvers only read them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ocra_utils import ShapeError

__all__ = ["QPProblem"]


@dataclass
class QPProblem:
    """A dense QP in the form above. ``n`` variables, ``n_eq`` equalities, ``n_in`` rows of C."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    b: np.ndarray = field(default_factory=lambda: np.zeros(0))
    C: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    l: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = self.H.shape[0]
        if self.A.size == 0:
            self.A = np.zeros((0, n))
        if self.C.size == 0:
            self.C = np.zeros((0, n))
        self.check()

    @property
    def n(self) -> int:
        """Number of variables."""
        return self.H.shape[0]

    @property
    def n_eq(self) -> int:
        """Number of equality rows."""
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        """Number of two-sided inequality rows."""
        return self.C.shape[0]

    def check(self) -> None:
        """Raise :class:`~ocra_utils.ShapeError` if the arrays do not fit together."""
        n = self.H.shape[0]
        m_eq, m_in = self.A.shape[0], self.C.shape[0]
        if (  # the common case in one expression; the messages below say what is wrong
            self.H.shape == (n, n) and self.g.shape == (n,) and self.A.shape == (m_eq, n)
            and self.b.shape == (m_eq,) and self.C.shape == (m_in, n)
            and self.l.shape == (m_in,) and self.u.shape == (m_in,)
            and (self.lb is None or self.lb.shape == (n,))
            and (self.ub is None or self.ub.shape == (n,))
        ):
            return
        expect = {
            "H": (self.H.shape, (n, n)),
            "g": (self.g.shape, (n,)),
            "A": (self.A.shape, (self.A.shape[0], n)),
            "b": (self.b.shape, (self.A.shape[0],)),
            "C": (self.C.shape, (self.C.shape[0], n)),
            "l": (self.l.shape, (self.C.shape[0],)),
            "u": (self.u.shape, (self.C.shape[0],)),
        }
        if self.lb is not None:
            expect["lb"] = (self.lb.shape, (n,))
        if self.ub is not None:
            expect["ub"] = (self.ub.shape, (n,))
        for name, (got, want) in expect.items():
            if got != want:
                raise ShapeError(f"QPProblem.{name}: expected shape {want}, got {got}")

    def objective(self, x: np.ndarray) -> float:
        """The cost ``0.5 x^T H x + g^T x`` (NaN if the data hold NaN)."""
        return 0.5 * float(x.dot(self.H.dot(x))) + float(self.g.dot(x))

    def primal_residual(self, x: np.ndarray) -> float:
        """Largest violation of any equality, inequality or bound at ``x`` (0 if feasible).

        NaN when the data or ``x`` hold NaN: a NaN row that a backend silently skipped shows
        up here instead of passing as satisfied.
        """
        worst = self.residual_without_inequalities(x)
        if self.C.shape[0] and worst == worst:
            cx = self.C.dot(x)
            worst = _worse(worst, _amax(self.l - cx))
            worst = _worse(worst, _amax(cx - self.u))
        return worst

    def residual_without_inequalities(self, x: np.ndarray) -> float:
        """:meth:`primal_residual` over the equalities and the bounds only (not ``C``).

        For callers that evaluate ``C x`` themselves (see
        :class:`~ocra_optim.solvers.WorkingSetSolver`).
        """
        worst = 0.0
        if self.A.shape[0]:
            r = self.A.dot(x)
            r -= self.b
            worst = _worse(worst, _amax(np.abs(r, out=r)))
        if self.lb is not None:
            worst = _worse(worst, _amax(self.lb - x))
        if self.ub is not None:
            worst = _worse(worst, _amax(x - self.ub))
        return worst


    def relative_violation(self, x: np.ndarray) -> float:
        """Largest violation of any constraint at ``x``, relative to the row's magnitudes.

        Row by row, the violation is divided by ``1 + |b_i| + sum_j |a_ij x_j|`` (for
        ``l <= C x <= u``: ``1 + sum_j |c_ij x_j|``; for a bound: ``1 + |x_i|``), the size of
        the terms whose rounding the row carries: a row of forces of 300 N met to 1e-12 N
        reads 3e-15, as does a row of 0.1 rad/s^2 met to 1e-16. ``inf`` when ``x`` or the
        data hold NaN or inf where it matters (a non-finite answer never passes).
        This is the quantity the controllers compare with their hard-constraint tolerance
        (``docs/conventions.md``).
        """
        none = _EMPTY
        worst = _relative_violation(
            self.A, self.b, self.C, self.l, self.u,
            none if self.lb is None else self.lb, none if self.ub is None else self.ub, x)
        return worst if worst == worst else math.inf


def _amax(a: np.ndarray) -> float:
    """``a.max()`` as a float, NaN if ``a`` holds one (argmax is much cheaper than max)."""
    return a.item(a.argmax())


def _worse(worst: float, value: float) -> float:
    """The larger of a running maximum and a new value; NaN sticks."""
    if value != value or worst != worst:
        return float("nan")
    return value if value > worst else worst


_EMPTY = np.zeros(0)


@njit(cache=True, fastmath={"reassoc", "contract"})  # reductions vectorised, NaN kept
def _relative_violation(A: np.ndarray, b: np.ndarray, C: np.ndarray, l: np.ndarray,
                        u: np.ndarray, lb: np.ndarray, ub: np.ndarray, x: np.ndarray) -> float:
    """:meth:`QPProblem.relative_violation` in one pass over the rows (NaN propagates)."""
    worst = 0.0
    n = x.shape[0]
    for i in range(A.shape[0]):
        s = 0.0
        mag = 1.0 + abs(b[i])
        for j in range(n):
            t = A[i, j] * x[j]
            s += t
            mag += abs(t)
        v = abs(s - b[i]) / mag
        if not v <= worst:
            worst = v  # NaN sticks: nothing is > NaN ... and NaN is not <= worst
            if v != v:
                return v
    for i in range(C.shape[0]):
        s = 0.0
        mag = 1.0
        for j in range(n):
            t = C[i, j] * x[j]
            s += t
            mag += abs(t)
        v = max(l[i] - s, s - u[i]) / mag
        if s != s or l[i] != l[i] or u[i] != u[i]:
            return math.nan
        if v > worst:
            worst = v
    for i in range(lb.shape[0]):
        v = (lb[i] - x[i]) / (1.0 + abs(x[i]))
        if not v <= worst:
            if v != v:
                return math.nan
            worst = v
    for i in range(ub.shape[0]):
        v = (x[i] - ub[i]) / (1.0 + abs(x[i]))
        if not v <= worst:
            if v != v:
                return math.nan
            worst = v
    return worst
