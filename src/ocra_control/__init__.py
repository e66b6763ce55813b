"""ocra_control: robot model, tasks, contacts, constraints, formulations and controllers.

A cycle reads::

    model.update(q, v)
    result = controller.compute()
"""

from .constraints import JointLimits, JointVelocityLimits, TorqueLimits
from .contacts import Contact, ContactSet, PlanarContact, PointContact, rectangle_corners
from .controllers import ControllerResult, ControllerStatus, WholeBodyController, WocraController
from .formulation import Formulation
from .model import RobotModel
from .tasks import (
    CartesianTask,
    CoMTask,
    ContactForceTask,
    FullPostureTask,
    MotionTask,
    OrientationTask,
    PartialPostureTask,
    PoseTask,
    PositionTask,
    Task,
    TorqueTask,
)
from .trajectories import (
    LinearInterpolationTrajectory,
    MinimumJerkTrajectory,
    Trajectory,
    TrajectorySample,
)

__all__ = [
    "CartesianTask",
    "CoMTask",
    "Contact",
    "ContactForceTask",
    "ContactSet",
    "ControllerResult",
    "ControllerStatus",
    "Formulation",
    "FullPostureTask",
    "JointLimits",
    "JointVelocityLimits",
    "LinearInterpolationTrajectory",
    "MinimumJerkTrajectory",
    "MotionTask",
    "OrientationTask",
    "PartialPostureTask",
    "PlanarContact",
    "PointContact",
    "PoseTask",
    "PositionTask",
    "RobotModel",
    "Task",
    "TorqueLimits",
    "TorqueTask",
    "Trajectory",
    "TrajectorySample",
    "WholeBodyController",
    "WocraController",
    "rectangle_corners",
]
