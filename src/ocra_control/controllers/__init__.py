"""Whole-body controllers: weighted (WOCRA) and, built on the same base, hierarchical."""

from .base import WholeBodyController
from .result import ControllerResult, ControllerStatus
from .wocra import WocraController

__all__ = ["ControllerResult", "ControllerStatus", "WholeBodyController", "WocraController"]
