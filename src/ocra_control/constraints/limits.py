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


@dataclass
class JointVelocityLimits:
    """Velocity limits reached no sooner than ``horizon`` seconds (``None``: the period)."""

    enabled: bool = True
    horizon: float | None = None


class AccelerationBounds:
    """Bounds on the actuated accelerations from the enabled position and velocity limits.

    Evaluated every cycle into preallocated arrays (a dozen vector operations). Where the
    two limits contradict each other the velocity bound wins (see the module docstring).
    """

    def __init__(self, na: int) -> None:
        self.lower = np.zeros(na)
        self.upper = np.zeros(na)
        self._a = np.zeros(na)
        self._b = np.zeros(na)

    def evaluate(
        self,
        position: JointLimits,
        velocity: JointVelocityLimits,
        q: np.ndarray,
        v: np.ndarray,
        q_min: np.ndarray,
        q_max: np.ndarray,
        v_max: np.ndarray,
        dt: float,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """``(lower, upper)`` [rad/s^2], or ``None`` when both limits are off."""
        if not (position.enabled or velocity.enabled):
            return None
        lo, hi, a, b = self.lower, self.upper, self._a, self._b
        if position.enabled:
            h = position.horizon
            k = 2.0 / (h * h)
            np.multiply(v, h, out=a)  # a = q + v h, the position reached at constant speed
            a += q
            np.subtract(q_min, a, out=lo)
            lo *= k
            np.subtract(q_max, a, out=hi)
            hi *= k
        if velocity.enabled:
            hv = velocity.horizon if velocity.horizon is not None else dt
            if not (math.isfinite(hv) and hv > 0):
                raise InvalidValueError(f"velocity limit horizon: expected > 0 [s], got {hv}")
            np.add(v, v_max, out=a)  # lower: (-v_max - v) / hv
            a *= -1.0 / hv
            np.subtract(v_max, v, out=b)  # upper: (v_max - v) / hv
            b *= 1.0 / hv
            if not position.enabled:
                lo[...] = a
                hi[...] = b
                return lo, hi
            np.maximum(lo, a, out=lo)
            np.minimum(hi, b, out=hi)
            # the two contradict each other (a > hi or b < lo before the merge) exactly where
            # the merged range is empty; there the velocity bound wins
            bad = lo > hi
            if np.count_nonzero(bad):
                lo[bad] = a[bad]
                hi[bad] = b[bad]
        return lo, hi
