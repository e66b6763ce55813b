"""Minimum-jerk trajectories through waypoints."""

from __future__ import annotations

from .base import WaypointTrajectory

__all__ = ["MinimumJerkTrajectory"]


class MinimumJerkTrajectory(WaypointTrajectory):
    """Minimum-jerk motion through waypoints, at rest at each of them.

    Each segment follows the fifth-order polynomial that minimizes the integrated squared
    jerk between two rest states (Flash and Hogan, 1985)::

        s(τ)   = 10τ³ − 15τ⁴ + 6τ⁵                 τ = (t − t_i) / T_i ∈ [0, 1]
        s'(τ)  = 30τ² − 60τ³ + 30τ⁴
        s''(τ) = 60τ − 180τ² + 120τ³

    and the sample is scaled to seconds: ``ds/dt = s'(τ) / T_i`` [1/s],
    ``d²s/dt² = s''(τ) / T_i²`` [1/s²] (OCRA left out these factors). Velocity and
    acceleration are zero at every waypoint; the peak speed of a segment, at its middle, is
    ``1.875 |Δp_i| / T_i``, and the peak acceleration ``(10 / √3) |Δp_i| / T_i²``.

    Waypoints and timing: see :class:`~ocra_control.trajectories.base.WaypointTrajectory`.

    Example::

        traj = MinimumJerkTrajectory([[0.0, 0.0], [0.1, 0.2]], durations=[2.0])
        ref = traj.sample(0.5)   # ref.position, ref.velocity [units/s], ref.acceleration
    """

    def time_scaling(self, tau: float) -> tuple[float, float, float]:
        t2 = tau * tau
        t3 = t2 * tau
        return (
            t3 * (10.0 - 15.0 * tau + 6.0 * t2),
            30.0 * t2 * (1.0 - 2.0 * tau + t2),
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
        )
