"""MuJoCo <-> Pinocchio: the one place where states, torques and wrenches change conventions.

The two libraries describe the same robot differently:

============================  ==================================  ==============================
quantity                      Pinocchio (the library's)           MuJoCo
============================  ==================================  ==============================
base orientation in ``q``     quaternion ``x, y, z, w``           quaternion ``w, x, y, z``
base linear velocity          base origin's, in the base frame    base origin's, in the world
base angular velocity         in the base frame                   in the base frame
joint order                   the URDF tree, depth first          another order (right leg first)
torques                       ``model.na`` actuated, model order  one actuator per joint, by name
============================  ==================================  ==============================

:class:`StateMap` matches joints and actuators **by name** and converts both ways. With
``T(q)`` the map ``qvel = T(q) v`` (the base rotation ``R`` on the linear block, a joint
permutation on the rest), the dynamics agree as ``M_pin = T^T M_mj T`` and
``h_pin = T^T (c_mj + M_mj Tdot v)``, ``Tdot v = [R (omega x v_lin); 0]``: see
``tests/icub/test_mjstate.py``.
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ocra_control import RobotModel
from ocra_utils import ModelError, ShapeError

__all__ = ["StateMap"]


class StateMap:
    """Converts states and torques between a :class:`RobotModel` and a MuJoCo model.

    Args:
        model: the Pinocchio-backed robot model (free-flyer root or fixed base).
        mjmodel: a MuJoCo model of the same robot: a free joint on the root body when
            ``model.floating_base``, one hinge/slide joint per actuated joint with the same
            name, and one actuator per actuated joint whose transmission is that joint.

    Raises:
        ModelError: the two models do not describe the same joints and actuators.
    """

    def __init__(self, model: RobotModel, mjmodel: mujoco.MjModel) -> None:
        self.model = model
        self.floating_base = model.floating_base
        self.nb = model.base_dofs
        free = [j for j in range(mjmodel.njnt)
                if mjmodel.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != (1 if self.floating_base else 0):
            raise ModelError(
                f"MuJoCo model has {len(free)} free joints; expected "
                f"{1 if self.floating_base else 0} for a "
                f"{'floating' if self.floating_base else 'fixed'}-base {model.name!r}"
            )
        qadr, vadr, act = [], [], []
        actuator_of = {int(mjmodel.actuator_trnid[a, 0]): a for a in range(mjmodel.nu)
                       if mjmodel.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
        for name in model.joint_names:
            jid = mujoco.mj_name2id(mjmodel, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise ModelError(f"joint {name!r} of {model.name!r} is not in the MuJoCo model")
            if jid not in actuator_of:
                raise ModelError(f"joint {name!r} has no MuJoCo actuator; expected one per joint")
            qadr.append(mjmodel.jnt_qposadr[jid])
            vadr.append(mjmodel.jnt_dofadr[jid])
            act.append(actuator_of[jid])
        if mjmodel.nv != model.nv or mjmodel.nu != model.na:
            raise ModelError(
                f"MuJoCo model has nv={mjmodel.nv}, nu={mjmodel.nu}; expected nv={model.nv}, "
                f"nu={model.na} as in {model.name!r}"
            )
        #: ``qpos[joint_qpos] = q[nq - na:]``, ``qvel[joint_dofs] = v[nb:]``,
        #: ``ctrl[actuators] = tau`` (all in the Pinocchio model's joint order).
        self.joint_qpos = np.array(qadr, dtype=int)
        self.joint_dofs = np.array(vadr, dtype=int)
        self.actuators = np.array(act, dtype=int)
        if self.floating_base:
            self.base_qpos = int(mjmodel.jnt_qposadr[free[0]])
            self.base_dof = int(mjmodel.jnt_dofadr[free[0]])
        self._nq_base = model.nq - model.na

    # ------------------------------------------------------------------ states

    def to_pinocchio(
        self, qpos: npt.ArrayLike, qvel: npt.ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` in Pinocchio's conventions from MuJoCo's ``(qpos, qvel)`` (new arrays)."""
        qpos = np.asarray(qpos, dtype=float)
        qvel = np.asarray(qvel, dtype=float)
        m = self.model
        q = np.empty(m.nq)
        v = np.empty(m.nv)
        q[self._nq_base:] = qpos[self.joint_qpos]
        v[self.nb:] = qvel[self.joint_dofs]
        if self.floating_base:
            b, d = self.base_qpos, self.base_dof
            quat = pin.Quaternion(*qpos[b + 3:b + 7])  # w, x, y, z
            quat.normalize()
            q[:3] = qpos[b:b + 3]
            q[3:7] = quat.coeffs()  # x, y, z, w
            v[:3] = quat.matrix().T @ qvel[d:d + 3]  # world -> base frame
            v[3:6] = qvel[d + 3:d + 6]
        return q, v

    def to_mujoco(
        self, q: npt.ArrayLike, v: npt.ArrayLike, qpos: np.ndarray, qvel: np.ndarray
    ) -> None:
        """Write a Pinocchio ``(q, v)`` into MuJoCo's ``qpos``/``qvel`` arrays (in place)."""
        m = self.model
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.shape != (m.nq,) or v.shape != (m.nv,):
            raise ShapeError(
                f"(q, v): expected shapes ({m.nq},), ({m.nv},), got {q.shape}, {v.shape}"
            )
        qpos[self.joint_qpos] = q[self._nq_base:]
        qvel[self.joint_dofs] = v[self.nb:]
        if self.floating_base:
            b, d = self.base_qpos, self.base_dof
            quat = pin.Quaternion(q[6], *q[3:6])  # from x, y, z, w
            quat.normalize()
            qpos[b:b + 3] = q[:3]
            qpos[b + 3:b + 7] = (quat.w, quat.x, quat.y, quat.z)
            qvel[d:d + 3] = quat.matrix() @ v[:3]  # base frame -> world
            qvel[d + 3:d + 6] = v[3:6]

    def velocity_map(self, q: npt.ArrayLike) -> np.ndarray:
        """The ``(nv, nv)`` matrix ``T(q)`` with ``qvel = T(q) v`` (for tests and analysis)."""
        m = self.model
        T = np.zeros((m.nv, m.nv))
        T[self.joint_dofs, np.arange(self.nb, m.nv)] = 1.0
        if self.floating_base:
            q = np.asarray(q, dtype=float)
            d = self.base_dof
            T[d:d + 3, 0:3] = pin.Quaternion(q[6], *q[3:6]).normalized().matrix()
            T[d + 3:d + 6, 3:6] = np.eye(3)
        return T

    # ------------------------------------------------------------------ torques

    def torques_to_ctrl(self, tau: np.ndarray, ctrl: np.ndarray) -> None:
        """Write the actuated torques ``tau`` (model order) [Nm] into MuJoCo's ``ctrl``."""
        ctrl[self.actuators] = tau

    def ctrl_to_torques(self, ctrl: npt.ArrayLike) -> np.ndarray:
        """The torques [Nm] in the model's order from MuJoCo's ``ctrl`` (a new array)."""
        return np.asarray(ctrl, dtype=float)[self.actuators]
