"""ocra_utils: the bottom layer of OCRA-Python.

Typed errors, array checks, quaternion and pose conversions, and a per-cycle telemetry
recorder. It depends on numpy only (lxml for the XML helpers, matplotlib optionally); the
rotation helpers of :mod:`.conversions` other than the quaternion orders are deprecated
(Pinocchio and scipy have them).
"""

from .arrays import (
    as_flag,
    as_floats,
    as_matrix,
    as_scalar,
    as_vector,
    broadcast_vector,
    check_nonnegative,
)
from .conversions import (
    matrix_to_pose,
    matrix_to_quat,
    matrix_to_rpy,
    pose_to_matrix,
    quat_conjugate,
    quat_multiply,
    quat_normalize,
    quat_slerp,
    quat_to_matrix,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    rpy_to_matrix,
    skew,
    so3_exp,
    so3_log,
)
from .errors import (
    DuplicateNameError,
    InvalidValueError,
    ModelError,
    OcraError,
    ProtocolError,
    ShapeError,
    SolverError,
    TaskSetError,
    UnknownFrameError,
    UnknownJointError,
    UnknownNameError,
    UnknownSolverError,
    UnknownTaskError,
    close_matches,
)
from .telemetry import Recorder, RunData

__all__ = [
    "DuplicateNameError",
    "InvalidValueError",
    "ModelError",
    "OcraError",
    "ProtocolError",
    "Recorder",
    "RunData",
    "ShapeError",
    "SolverError",
    "TaskSetError",
    "UnknownFrameError",
    "UnknownJointError",
    "UnknownNameError",
    "UnknownSolverError",
    "UnknownTaskError",
    "as_flag",
    "as_floats",
    "as_matrix",
    "as_scalar",
    "as_vector",
    "broadcast_vector",
    "check_nonnegative",
    "close_matches",
    "matrix_to_pose",
    "matrix_to_quat",
    "matrix_to_rpy",
    "pose_to_matrix",
    "quat_conjugate",
    "quat_multiply",
    "quat_normalize",
    "quat_slerp",
    "quat_to_matrix",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
    "rpy_to_matrix",
    "skew",
    "so3_exp",
    "so3_log",
]
