"""Piecewise-linear trajectories through waypoints."""

from __future__ import annotations

from .base import WaypointTrajectory

__all__ = ["LinearInterpolationTrajectory"]


class LinearInterpolationTrajectory(WaypointTrajectory):
    """Constant-velocity motion from waypoint to waypoint.

    ``s(τ) = τ``, so on segment ``i`` the velocity is the constant ``Δp_i / T_i`` (for poses,
    the angular velocity is the constant ``R_i φ_i / T_i`` in world axes) and the
    acceleration is zero. The velocity jumps at the waypoints (at a waypoint's time the
    sample has the velocity of the segment that starts there; at the end it is zero), so
    the acceleration there is not defined and is reported as zero: a task tracking this
    trajectory sees the jumps through its velocity error.

    Waypoints and timing: see :class:`~ocra_control.trajectories.base.WaypointTrajectory`.
    """

    def time_scaling(self, tau: float) -> tuple[float, float, float]:
        return tau, 1.0, 0.0
