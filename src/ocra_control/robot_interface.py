"""The robot interface: what a control loop needs from a robot, simulated or real.

A :class:`RobotInterface` reads the measured state, takes joint torques and advances time.
The controller server (``ocra_coms``) hosts any object with this shape; ``ocra_icub`` gives
one backed by MuJoCo, and :class:`IntegratedRobot` here integrates a :class:`RobotModel`'s
own dynamics (the QP's accelerations), which checks a controller against itself.

Conventions (Pinocchio's, the same as the rest of the library):

* ``q = [p, quat(x, y, z, w), joints]`` for a floating base, ``q = joints`` for a fixed one,
  with the joints in the Pinocchio model's order; ``p`` in the world frame [m].
* ``v = [v_base, omega_base, joint rates]``, the base twist expressed in the base frame
  (Pinocchio's LOCAL frame) [m/s, rad/s].
* ``tau``: one torque per actuated joint, in the model's actuated order [Nm].
* ``time``: the robot's clock [s], starting at 0 after :meth:`RobotInterface.reset`.

A cycle of a loop reads::

    q, v = robot.state()
    model.update(q, v)
    result = controller.compute()
    robot.step(result.tau)        # tau acts on the state it was computed from

:meth:`RobotInterface.step` applies ``tau`` for one period ``dt`` starting from the state last
returned by :meth:`RobotInterface.state`, then advances the clock by ``dt``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from ocra_utils import InvalidValueError, ShapeError

from .model import RobotModel

__all__ = ["IntegratedRobot", "RobotInterface"]


@runtime_checkable
class RobotInterface(Protocol):
    """A robot a control loop can drive (see the module docstring for the conventions).

    Attributes:
        dt: the period of one :meth:`step` [s].
        time: the robot's clock [s].
    """

    dt: float

    @property
    def time(self) -> float:
        """The robot's clock [s]."""
        ...

    def reset(self) -> None:
        """Return to the start state, clock at 0."""
        ...

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The measured state ``(q, v)`` in Pinocchio's conventions (copies)."""
        ...

    def step(self, tau: np.ndarray) -> None:
        """Apply the actuated joint torques ``tau`` [Nm] for one period ``dt``."""
        ...


class IntegratedRobot:
    """A robot whose dynamics are the model's own: it integrates a given acceleration.

    The QP returns accelerations consistent with its torques and contact forces, so the
    loop integrates ``dv`` rather than re-solving the forward dynamics (which would need the
    contact forces too). Call :meth:`set_acceleration` with ``result.dv`` before
    :meth:`step`; ``tau`` is only checked and remembered. Semi-implicit Euler on the
    configuration manifold::

        v <- v + dv dt,    q <- q (+) v dt      (pinocchio.integrate)

    Args:
        model: the robot model (its ``home`` is the start state unless ``q0`` is given).
        dt: the period [s].
        q0, v0: the start state (defaults: ``model.home`` and zeros).
    """

    def __init__(
        self,
        model: RobotModel,
        dt: float = 1e-3,
        q0: np.ndarray | None = None,
        v0: np.ndarray | None = None,
    ) -> None:
        if not (np.isfinite(dt) and dt > 0.0):
            raise InvalidValueError(f"dt: expected a finite period > 0 [s], got {dt}")
        self.model = model
        self.dt = float(dt)
        self._q0 = np.array(model.home if q0 is None else q0, dtype=float)
        self._v0 = np.zeros(model.nv) if v0 is None else np.array(v0, dtype=float)
        if self._q0.shape != (model.nq,):
            raise ShapeError(f"q0: expected shape ({model.nq},), got {self._q0.shape}")
        if self._v0.shape != (model.nv,):
            raise ShapeError(f"v0: expected shape ({model.nv},), got {self._v0.shape}")
        self._dv = np.zeros(model.nv)
        self.tau = np.zeros(model.na)
        self.reset()

    @property
    def time(self) -> float:
        """The robot's clock [s]."""
        return self._steps * self.dt

    def reset(self) -> None:
        """Back to the start state, clock at 0."""
        self._q = self._q0.copy()
        self._v = self._v0.copy()
        self._dv[:] = 0.0
        self._steps = 0

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)``, copies."""
        return self._q.copy(), self._v.copy()

    def set_acceleration(self, dv: np.ndarray) -> None:
        """The generalized acceleration to integrate at the next :meth:`step` [m/s^2, rad/s^2]."""
        dv = np.asarray(dv, dtype=float)
        if dv.shape != (self.model.nv,):
            raise ShapeError(f"dv: expected shape ({self.model.nv},), got {dv.shape}")
        self._dv[:] = dv

    def step(self, tau: np.ndarray) -> None:
        """Integrate one period with the acceleration last set (``tau`` is remembered)."""
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.model.na,):
            raise ShapeError(f"tau: expected shape ({self.model.na},), got {tau.shape}")
        self.tau[:] = tau
        self._v += self._dv * self.dt
        self._q = pin.integrate(self.model.model, self._q, self._v * self.dt)
        self._steps += 1
