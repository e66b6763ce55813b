"""Constraints of the whole-body QP besides the equations of motion and the contacts."""

from .limits import JointLimits, JointVelocityLimits, TorqueLimits, combine_bounds

__all__ = ["JointLimits", "JointVelocityLimits", "TorqueLimits", "combine_bounds"]
