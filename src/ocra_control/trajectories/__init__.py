"""Desired-state trajectories to stream into tasks: minimum jerk and linear interpolation.

Both pass through waypoints (points in ``R^d`` or ``pinocchio.SE3`` poses) at given times,
durations or speeds, and give ``sample(t) -> TrajectorySample(position, velocity,
acceleration)`` in SI units (poses: 6-vector twists ``[linear; angular]`` in world-aligned
axes, Pinocchio's ``LOCAL_WORLD_ALIGNED``).
"""

from .base import (
    DEFAULT_MAX_VELOCITY,
    DEFAULT_MIN_DURATION,
    Trajectory,
    TrajectorySample,
    WaypointTrajectory,
)
from .linear import LinearInterpolationTrajectory
from .minimum_jerk import MinimumJerkTrajectory

__all__ = [
    "DEFAULT_MAX_VELOCITY",
    "DEFAULT_MIN_DURATION",
    "LinearInterpolationTrajectory",
    "MinimumJerkTrajectory",
    "Trajectory",
    "TrajectorySample",
    "WaypointTrajectory",
]
