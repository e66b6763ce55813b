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

import numpy as np
from numba import njit

from ocra_utils import InvalidValueError

__all__ = ["JointLimits", "JointVelocityLimits", "TorqueLimits", "clip_torques"]


class _Switch:
    """A limit that can be switched on and off; its fields are checked when set."""

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled

    @property
    def enabled(self) -> bool:
        """Whether the limit is a constraint of the QPs."""
        return self._enabled

    @enabled.setter
    def enabled(self, value: bool) -> None:
        if not isinstance(value, (bool, np.bool_)):
            raise InvalidValueError(f"{type(self).__name__}.enabled: expected True or False, "
                                    f"got {value!r}")
        self._enabled = bool(value)

    def __repr__(self) -> str:
        fields = ", ".join(f"{k.lstrip('_')}={v!r}" for k, v in vars(self).items())
        return f"{type(self).__name__}({fields})"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and vars(other) == vars(self)

    __hash__ = None  # type: ignore[assignment]  # mutable


def _horizon(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(value) and value > 0):
        raise InvalidValueError(f"{what}: expected a finite number of seconds > 0, got {value!r}")
    return float(value)


class TorqueLimits(_Switch):
    """``|tau| <= tau_max`` with the model's limits (joints with ``inf`` are unbounded)."""

    def bounds(self, tau_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper torque bounds [Nm]."""
        return -tau_max, tau_max


@njit(cache=True)
def clip_torques(tau: np.ndarray, tau_max: np.ndarray, accept: np.ndarray,
                 out: np.ndarray) -> float:
    """Clip ``tau`` to ``[-tau_max, tau_max]`` into ``out`` (rounding at the limits).

    Returns ``-inf`` when every ``|tau_i| <= accept_i``; otherwise the largest excess
    ``|tau_i| - tau_max_i`` [Nm], and ``out`` is not to be used (a QP solution that far out
    is a failure, not rounding). NaN counts as out of range.
    """
    for i in range(tau.shape[0]):
        t = tau[i]
        if not abs(t) <= accept[i]:
            worst = -math.inf
            for j in range(tau.shape[0]):
                over = abs(tau[j]) - tau_max[j]
                if over != over:
                    return math.inf
                if over > worst:
                    worst = over
            return worst
        m = tau_max[i]
        out[i] = m if t > m else (-m if t < -m else t)
    return -math.inf


class JointLimits(_Switch):
    """Position limits through an acceleration bound over ``horizon`` seconds."""

    def __init__(self, enabled: bool = True, horizon: float = 0.1) -> None:
        super().__init__(enabled)
        self.horizon = horizon

    @property
    def horizon(self) -> float:
        """The horizon ``h`` [s] (finite, > 0)."""
        return self._horizon

    @horizon.setter
    def horizon(self, value: float) -> None:
        self._horizon = _horizon(value, "joint limit horizon")


class JointVelocityLimits(_Switch):
    """Velocity limits reached no sooner than ``horizon`` seconds (``None``: the period)."""

    def __init__(self, enabled: bool = True, horizon: float | None = None) -> None:
        super().__init__(enabled)
        self.horizon = horizon

    @property
    def horizon(self) -> float | None:
        """The horizon ``h_v`` [s] (finite, > 0), or ``None`` for the control period."""
        return self._horizon

    @horizon.setter
    def horizon(self, value: float | None) -> None:
        self._horizon = None if value is None else _horizon(value, "velocity limit horizon")


class AccelerationBounds:
    """Bounds on the actuated accelerations from the enabled position and velocity limits.

    Evaluated every cycle into preallocated arrays by one compiled loop. Where the two
    limits contradict each other the velocity bound wins (see the module docstring). A
    joint without a position coordinate (``q`` NaN, see
    :meth:`~ocra_control.RobotModel.joint_positions`) has no position bound.
    """

    def __init__(self, na: int) -> None:
        self.lower = np.zeros(na)
        self.upper = np.zeros(na)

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
        hv = dt
        if velocity.enabled:
            hv = velocity.horizon if velocity.horizon is not None else dt
            if not (math.isfinite(hv) and hv > 0):
                raise InvalidValueError(f"velocity limit horizon: expected > 0 [s], got {hv}")
        _acceleration_bounds(q, v, q_min, q_max, v_max, position.horizon, hv,
                             position.enabled, velocity.enabled, self.lower, self.upper)
        return self.lower, self.upper


@njit(cache=True)
def _acceleration_bounds(
    q: np.ndarray, v: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, v_max: np.ndarray,
    h: float, hv: float, position: bool, velocity: bool, lower: np.ndarray, upper: np.ndarray,
) -> None:
    """The bounds of the module docstring, joint by joint, into ``lower`` and ``upper``."""
    k = 2.0 / (h * h)
    for i in range(q.shape[0]):
        lo = -math.inf
        hi = math.inf
        if position:
            reached = q[i] + v[i] * h  # the position reached at constant speed
            if reached == reached:
                lo = (q_min[i] - reached) * k
                hi = (q_max[i] - reached) * k
        if velocity:
            vlo = -(v_max[i] + v[i]) / hv
            vhi = (v_max[i] - v[i]) / hv
            if vlo > lo:
                lo = vlo
            if vhi < hi:
                hi = vhi
            if lo > hi:  # contradictory: the velocity bound wins
                lo = vlo
                hi = vhi
        lower[i] = lo
        upper[i] = hi
