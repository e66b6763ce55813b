"""The full and the reduced formulations of the whole-body QP.

Unknown blocks: accelerations ``dv`` (nv), actuated torques ``tau`` (na), contact point forces
``f`` (3 per point, world-aligned, acting on the robot). Equations of motion::

    M dv + h = S^T tau + J_c^T f

*Full*: ``x = [dv, tau, f]``; the equations of motion are ``nv`` equality rows
``[M, -S^T, -J_c^T] x = -h``. Every block is a slice of ``x``.

*Reduced*: ``x = [tau, f]``; ``dv`` is eliminated through the dynamics::

    dv = M^-1 (S^T tau + J_c^T f - h) = T x + t,   T = M^-1 [S^T, J_c^T],   t = -M^-1 h

so every term on ``dv`` is mapped through ``(T, t)``. The QP is smaller (no ``dv``, no
dynamics rows) but its Hessian is denser. Both give the same solution for the same costs (the
regularisation on ``dv`` is mapped too), which the tests check.
"""

from __future__ import annotations

import enum

import numpy as np

from ocra_optim.assembly import BlockMap, QPAssembler, VariableLayout
from ocra_utils import UnknownNameError

from .model import RobotModel

__all__ = ["Formulation", "FormulationMaps"]


class Formulation(str, enum.Enum):
    """Which decision vector the QP uses."""

    FULL = "full"
    REDUCED = "reduced"

    @classmethod
    def parse(cls, value: str | Formulation) -> Formulation:
        """From a name (case-insensitive) or a member; unknown names raise with suggestions."""
        if isinstance(value, Formulation):
            return value
        try:
            return cls(str(value).lower())
        except ValueError:
            err = UnknownNameError(str(value), [m.value for m in cls], "(formulation)")
            err.kind = "formulation"
            raise err from None


class FormulationMaps:
    """The decision-vector layout and the block maps of one formulation, for fixed sizes."""

    def __init__(self, formulation: Formulation, model: RobotModel, n_forces: int) -> None:
        self.formulation = formulation
        nv, na, nf = model.nv, model.na, n_forces
        self.nv, self.na, self.nf = nv, na, nf
        self.nb = model.base_dofs
        if formulation is Formulation.FULL:
            self.layout = VariableLayout([("dv", nv), ("tau", na), ("f", nf)])
            self.dv = BlockMap.slice_of(self.layout["dv"])
            self.T = np.zeros((0, 0))
            self.t = np.zeros(0)
        else:
            self.layout = VariableLayout([("tau", na), ("f", nf)])
            self.T = np.zeros((nv, na + nf))
            self.t = np.zeros(nv)
            self.dv = BlockMap.mapped(self.T, self.t)
        self.tau = BlockMap.slice_of(self.layout["tau"])
        self.f = BlockMap.slice_of(self.layout["f"])
        self.n = self.layout.size

    @property
    def dynamics_rows(self) -> int:
        """Equality rows the dynamics take in this formulation."""
        return self.nv if self.formulation is Formulation.FULL else 0

    def update(self, model: RobotModel, Jc: np.ndarray) -> None:
        """Refresh the dv map for the current state (reduced only; needs ``model.Minv``)."""
        if self.formulation is Formulation.REDUCED:
            Minv = model.mass_matrix_inverse()
            T = self.T
            T[:, : self.na] = Minv[:, self.nb :]
            if self.nf:
                np.matmul(Minv, Jc.T, out=T[:, self.na :])
            np.matmul(Minv, model.h, out=self.t)
            np.negative(self.t, out=self.t)

    def add_dynamics(self, asm: QPAssembler, model: RobotModel, Jc: np.ndarray) -> None:
        """Full only: the rows ``M dv - S^T tau - J_c^T f = -h``."""
        if self.formulation is not Formulation.FULL:
            return
        A, b = asm.equality_rows(self.nv)
        nv, na = self.nv, self.na
        A[:, :nv] = model.M
        # -S^T: -1 on the actuated rows of the tau columns
        A[self.nb :, nv : nv + na].flat[:: na + 1] = -1.0
        if self.nf:
            A[:, nv + na :] = -Jc.T
        np.negative(model.h, out=b)

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(dv, tau, f)`` from a solution ``x``."""
        return self.dv.value(x), x[self.tau.columns], x[self.f.columns]
