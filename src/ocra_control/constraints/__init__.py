"""Constraints of the whole-body QP besides the equations of motion and the contacts.

One contract (:mod:`.base`): a constraint states bounds or rows over one block of unknowns
(``dv``, ``tau`` or ``f``); the joint and torque limits are instances, users add their own
with ``controller.add_constraint(c)``.
"""

from .base import BoundConstraint, Constraint, ConstraintContext, RowConstraint
from .limits import AccelerationBounds, JointLimits, JointVelocityLimits, TorqueLimits

__all__ = [
    "AccelerationBounds",
    "BoundConstraint",
    "Constraint",
    "ConstraintContext",
    "JointLimits",
    "JointVelocityLimits",
    "RowConstraint",
    "TorqueLimits",
]
