"""Constraints of the whole-body QP besides the equations of motion and the contacts."""

from .limits import AccelerationBounds, JointLimits, JointVelocityLimits, TorqueLimits

__all__ = ["AccelerationBounds", "JointLimits", "JointVelocityLimits", "TorqueLimits"]
