"""The dense quadratic program every controller hands to a solver.

.. math::

    \\min_x \\; \\tfrac12 x^T H x + g^T x
    \\quad \\text{s.t.} \\quad A x = b, \\quad l \\le C x \\le u, \\quad x_{lb} \\le x \\le x_{ub}

``l``/``u`` entries may be ``-inf``/``+inf`` for one-sided rows; ``lb``/``ub`` may be ``None``
(no bounds) or contain infinities. The arrays are owned by whoever builds the problem (the
controllers fill them in place every cycle); solvers only read them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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
        return float(0.5 * (x @ (self.H @ x)) + self.g @ x)

    def primal_residual(self, x: np.ndarray) -> float:
        """Largest violation of any equality, inequality or bound at ``x`` (0 if feasible).

        NaN when the data or ``x`` hold NaN: a NaN row that a backend silently skipped shows
        up here instead of passing as satisfied.
        """
        parts = []
        if self.n_eq:
            r = self.A @ x
            r -= self.b
            parts.append(np.abs(r, out=r).max())
        if self.n_in:
            cx = self.C @ x
            parts.append((self.l - cx).max())
            parts.append((cx - self.u).max())
        if self.lb is not None:
            parts.append((self.lb - x).max())
        if self.ub is not None:
            parts.append((x - self.ub).max())
        worst = 0.0
        for value in parts:
            if value != value:  # NaN
                return float("nan")
            if value > worst:
                worst = float(value)
        return worst
