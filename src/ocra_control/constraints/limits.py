"""Joint torque, position and velocity limits, stated on the QP unknowns.

All three are on by default (OCRA declared them but never switched them on) and can be turned
off per controller (``WocraController(..., joint_limits=False)``, or
``controller.joint_limits.enabled = False`` at run time). Each is a
:class:`~ocra_control.constraints.BoundConstraint` (see :mod:`ocra_control.constraints.base`),
in every controller's :attr:`~ocra_control.WholeBodyController.constraints` beside the
user's own.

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

from .base import BoundConstraint, Bounds, ConstraintContext, check_context

__all__ = ["JointLimits", "JointVelocityLimits", "TorqueLimits", "clip_torques"]


def _horizon(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(value) and value > 0):
        raise InvalidValueError(f"{what}: expected a finite number of seconds > 0, got {value!r}")
    return float(value)


class TorqueLimits(BoundConstraint):
    """``|tau| <= tau_max`` with the model's limits (joints with ``inf`` are unbounded)."""

    block = "tau"

    def __init__(self, enabled: bool = True, name: str = "torque_limits") -> None:
        super().__init__(name, enabled)

    def bounds(self, context: ConstraintContext) -> Bounds | None:
        """``(-tau_max, tau_max)`` [Nm], or ``None`` when no joint has a finite limit."""
        check_context(context, self.name)
        model = context.model
        if not model.has_torque_limits:
            return None
        return model.torque_range()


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


class _AccelerationBound(BoundConstraint):
    """A bound on the actuated rows of ``dv``, evaluated by :func:`_acceleration_bounds`."""

    block = "dv"
    _lower = np.zeros(0)
    _upper = np.zeros(0)

    def bind(self, context: ConstraintContext) -> None:
        check_context(context, self.name)
        na = context.model.na
        if self._lower.shape != (na,):
            self._lower = np.zeros(na)
            self._upper = np.zeros(na)

    def _evaluate(self, context: ConstraintContext, position: bool, velocity: bool,
                  h: float, hv: float | None) -> Bounds:
        model = context.model
        if self._lower.shape != (model.na,):
            self.bind(context)
        hv = context.dt if hv is None else hv
        if not (math.isfinite(hv) and hv > 0):
            raise InvalidValueError(f"velocity limit horizon: expected > 0 [s], got {hv}")
        _acceleration_bounds(model.joint_positions(), model.joint_velocities(), model.q_min,
                             model.q_max, model.v_max, h, hv, position, velocity,
                             self._lower, self._upper)
        return self._lower, self._upper, slice(model.base_dofs, model.nv)

    def _state(self) -> dict[str, object]:
        return {k: v for k, v in vars(self).items()
                if k not in ("_lower", "_upper", "velocity")}

    def __repr__(self) -> str:
        fields = ", ".join(f"{k.lstrip('_')}={v!r}" for k, v in self._state().items())
        return f"{type(self).__name__}({fields})"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other._state() == self._state()  # type: ignore[attr-defined]

    __hash__ = None  # type: ignore[assignment]  # mutable


class JointVelocityLimits(_AccelerationBound):
    """Velocity limits reached no sooner than ``horizon`` seconds (``None``: the period).

    When the controller's :class:`JointLimits` are enabled too, they evaluate both bounds
    in one pass (the contradiction rule of the module docstring needs both) and this
    constraint adds nothing of its own.
    """

    def __init__(self, enabled: bool = True, horizon: float | None = None,
                 name: str = "velocity_limits") -> None:
        super().__init__(name, enabled)
        self.horizon = horizon
        self._merged_into: JointLimits | None = None

    @property
    def horizon(self) -> float | None:
        """The horizon ``h_v`` [s] (finite, > 0), or ``None`` for the control period."""
        return self._horizon

    @horizon.setter
    def horizon(self, value: float | None) -> None:
        self._horizon = None if value is None else _horizon(value, "velocity limit horizon")

    def _state(self) -> dict[str, object]:
        state = super()._state()
        state.pop("_merged_into", None)
        return state

    def bounds(self, context: ConstraintContext) -> Bounds | None:
        """``((-v_max - v) / h_v, (v_max - v) / h_v)`` on the actuated accelerations."""
        check_context(context, self.name)
        merged = self._merged_into
        if merged is not None and merged.enabled and merged.velocity is self:
            return None  # evaluated with the position limits
        return self._evaluate(context, False, True, 1.0, self._horizon)


class JointLimits(_AccelerationBound):
    """Position limits through an acceleration bound over ``horizon`` seconds.

    ``velocity``: the velocity limits evaluated together with these (the controller sets
    its own); where both bounds are on, the tighter side wins and, where they contradict
    each other, the velocity bound (module docstring).
    """

    def __init__(self, enabled: bool = True, horizon: float = 0.1,
                 name: str = "joint_limits") -> None:
        super().__init__(name, enabled)
        self.horizon = horizon
        self.velocity: JointVelocityLimits | None = None

    @property
    def horizon(self) -> float:
        """The horizon ``h`` [s] (finite, > 0)."""
        return self._horizon

    @horizon.setter
    def horizon(self, value: float) -> None:
        self._horizon = _horizon(value, "joint limit horizon")

    def merge(self, velocity: JointVelocityLimits | None) -> None:
        """Evaluate ``velocity`` together with these limits (``None``: on their own)."""
        if velocity is not None and not isinstance(velocity, JointVelocityLimits):
            raise InvalidValueError(f"{self.name}.merge: expected JointVelocityLimits or None, "
                                    f"got {type(velocity).__name__}")
        if self.velocity is not None and self.velocity._merged_into is self:
            self.velocity._merged_into = None
        self.velocity = velocity
        if velocity is not None:
            velocity._merged_into = self

    def bounds(self, context: ConstraintContext) -> Bounds | None:
        """``2 (q_min - q - v h) / h^2 <= dv <= 2 (q_max - q - v h) / h^2`` on the actuated
        accelerations, combined with the merged velocity limits when they are enabled."""
        check_context(context, self.name)
        vel = self.velocity
        if vel is not None and vel.enabled:
            return self._evaluate(context, True, True, self._horizon, vel.horizon)
        return self._evaluate(context, True, False, self._horizon, None)


class AccelerationBounds:
    """The bounds of the module docstring on raw arrays (the kernel :class:`JointLimits` and
    :class:`JointVelocityLimits` evaluate through), into preallocated arrays."""

    def __init__(self, na: int) -> None:
        self.lower = np.zeros(na)
        self.upper = np.zeros(na)

    def evaluate(
        self, position: JointLimits, velocity: JointVelocityLimits, q: np.ndarray,
        v: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, v_max: np.ndarray, dt: float,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """``(lower, upper)`` [rad/s^2], or ``None`` when both limits are off."""
        if not (position.enabled or velocity.enabled):
            return None
        hv = dt if velocity.horizon is None else velocity.horizon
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
