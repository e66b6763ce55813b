"""ocra_utils: the bottom layer of OCRA-Python.

Typed errors, array checks, quaternion and pose conversions, and a per-cycle telemetry
recorder. It depends on numpy only (lxml for the XML helpers, matplotlib optionally).
"""

from .arrays import as_matrix, as_vector, broadcast_vector, check_nonnegative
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

__all__ = [
    "DuplicateNameError",
    "InvalidValueError",
    "ModelError",
    "OcraError",
    "ProtocolError",
    "ShapeError",
    "SolverError",
    "TaskSetError",
    "UnknownFrameError",
    "UnknownJointError",
    "UnknownNameError",
    "UnknownSolverError",
    "UnknownTaskError",
    "as_matrix",
    "as_vector",
    "broadcast_vector",
    "check_nonnegative",
    "close_matches",
]
