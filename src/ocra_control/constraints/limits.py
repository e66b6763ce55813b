"""Joint torque, position and velocity limits, stated on the QP unknowns.

All three are on by default (OCRA declared them but never switched them on) and can be turned
off per controller (``WocraController(..., joint_limits=False)``).

Torque limits (bounds on ``tau``)::

    -tau_max <= tau <= tau_max                                             [Nm]

Joint position limits, as an acceleration bound over a horizon ``h`` [s]: the joint, moving
with constant acceleration ``dv`` for ``h`` seconds, stays in range::

    q_min <= q + v h + dv h^2 / 2 <= q_max
    =>  2 (q_min - q - v h) / h^2  <=  dv  <=  2 (q_max - q - v h) / h^2

Joint velocity limits, reached no sooner than in ``h_v`` seconds (``h_v`` defaults to the
control period ``dt``)::

    (-v_max - v) / h_v  <=  dv  <=  (v_max - v) / h_v

Both are bounds on the actuated rows of ``dv``; where they are combined the tighter side wins,
and where they contradict each other (only possible once a limit is already violated) the
velocity bound wins, so the bounds are never empty. Joints whose limits are infinite give
infinite bounds (no constraint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ocra_utils import InvalidValueError

__all__ = ["JointLimits", "JointVelocityLimits", "TorqueLimits"]


@dataclass
class TorqueLimits:
    """``|tau| <= tau_max`` with the model's limits (joints with ``inf`` are unbounded)."""

    enabled: bool = True

    def bounds(self, tau_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper torque bounds [Nm]."""
        return -tau_max, tau_max


@dataclass
class JointLimits:
    """Position limits through an acceleration bound over ``horizon`` seconds."""

    enabled: bool = True
    horizon: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.horizon) and self.horizon > 0):
            raise InvalidValueError(f"joint limit horizon: expected > 0 [s], got {self.horizon}")

    def bounds(
        self, q: np.ndarray, v: np.ndarray, q_min: np.ndarray, q_max: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Acceleration bounds of the actuated joints [rad/s^2]."""
        h = self.horizon
        k = 2.0 / (h * h)
        ahead = q + v * h
        lo = q_min - ahead
        lo *= k
        hi = q_max - ahead
        hi *= k
        return lo, hi


@dataclass
class JointVelocityLimits:
    """Velocity limits reached no sooner than ``horizon`` seconds (``None``: the period)."""

    enabled: bool = True
    horizon: float | None = None

    def bounds(
        self, v: np.ndarray, v_max: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Acceleration bounds of the actuated joints [rad/s^2]."""
        h = self.horizon if self.horizon is not None else dt
        if not (math.isfinite(h) and h > 0):
            raise InvalidValueError(f"velocity limit horizon: expected > 0 [s], got {h}")
        lo = -v_max - v
        lo /= h
        hi = v_max - v
        hi /= h
        return lo, hi


def combine_bounds(
    lower: list[np.ndarray], upper: list[np.ndarray], priority_last: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Intersect several bound pairs; where empty, the last pair wins (see module docs)."""
    lo, hi = lower[0], upper[0]
    if len(lower) == 1:
        return lo, hi
    lo, hi = lo.copy(), hi.copy()
    for a, b in zip(lower[1:], upper[1:], strict=True):
        np.maximum(lo, a, out=lo)
        np.minimum(hi, b, out=hi)
    empty = lo > hi
    if priority_last and np.any(empty):
        lo[empty] = lower[-1][empty]
        hi[empty] = upper[-1][empty]
    return lo, hi
