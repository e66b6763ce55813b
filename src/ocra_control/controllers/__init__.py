"""Whole-body controllers: weighted (WOCRA) and, built on the same base, hierarchical."""

from .base import WholeBodyController
from .hocra import CascadeController, HocraController
from .hybrid import HybridController
from .result import ControllerResult, ControllerStatus
from .wocra import WocraController

__all__ = [
    "CascadeController",
    "ControllerResult",
    "ControllerStatus",
    "HocraController",
    "HybridController",
    "WholeBodyController",
    "WocraController",
]
