"""The pluggable QP solver layer: one adapter per backend behind :class:`QPSolver`.

``get_solver(name, **options)`` gives a solver; ``solver.solve(problem)`` a
:class:`~ocra_optim.solution.QPSolution`. See :mod:`.base` for the contract every adapter
keeps, and each adapter's module for the form its backend expects and how ours maps onto it.

The adapter classes (``QuadprogSolver``, ``ProxsuiteSolver``, ``DaqpSolver``,
``QpsolversSolver``) are importable from here; their backend is imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from .base import QPSolver, screen_problem
from .prediction import ActiveSetPredictor
from .registry import available_solvers, get_solver
from .working_set import WorkingSetSolver

__all__ = [
    "ActiveSetPredictor",
    "DaqpSolver",
    "ProxsuiteSolver",
    "QPSolver",
    "QpsolversSolver",
    "QuadprogSolver",
    "WorkingSetSolver",
    "available_solvers",
    "get_solver",
    "screen_problem",
]

_LAZY = {
    "QuadprogSolver": "quadprog_",
    "ProxsuiteSolver": "proxsuite_",
    "DaqpSolver": "daqp_",
    "QpsolversSolver": "qpsolvers_",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
