"""Solvers by name: :func:`get_solver` and :func:`available_solvers`.

Names:

* ``"quadprog"``, ``"proxsuite"``, ``"daqp"``: the dedicated adapters
  (:class:`~ocra_optim.solvers.quadprog_.QuadprogSolver`,
  :class:`~ocra_optim.solvers.proxsuite_.ProxsuiteSolver`,
  :class:`~ocra_optim.solvers.daqp_.DaqpSolver`), when their package is installed;
* any other name in ``qpsolvers.available_solvers`` (``"osqp"``, ``"proxqp"``,
  ``"clarabel"``...): the generic :class:`~ocra_optim.solvers.qpsolvers_.QpsolversSolver`;
* ``"qpsolvers:<name>"``: the generic adapter for any qpsolvers backend, also one that has a
  dedicated adapter (``"qpsolvers:quadprog"``), e.g. to compare the two paths.

Names are case-insensitive. The backend packages are imported when a solver of theirs is
first asked for, not when :mod:`ocra_optim` is imported.
"""

from __future__ import annotations

import importlib
import importlib.util
from functools import cache
from typing import Any

from ocra_utils import UnknownSolverError

from .base import QPSolver

__all__ = ["DEDICATED", "GENERIC_PREFIX", "available_solvers", "get_solver"]

#: Dedicated adapters: name -> (backend package, adapter module, adapter class).
DEDICATED: dict[str, tuple[str, str, str]] = {
    "quadprog": ("quadprog", "quadprog_", "QuadprogSolver"),
    "proxsuite": ("proxsuite", "proxsuite_", "ProxsuiteSolver"),
    "daqp": ("daqp", "daqp_", "DaqpSolver"),
}

#: Prefix that forces the generic qpsolvers adapter.
GENERIC_PREFIX = "qpsolvers:"


@cache
def _installed(package: str) -> bool:
    try:
        return importlib.util.find_spec(package) is not None
    except (ImportError, ValueError):
        return False


def _qpsolvers_backends() -> list[str]:
    if not _installed("qpsolvers"):
        return []
    try:
        import qpsolvers
    except ImportError:
        return []
    return list(qpsolvers.available_solvers)


def available_solvers() -> list[str]:
    """Names :func:`get_solver` accepts (besides the ``"qpsolvers:<name>"`` forms).

    The dedicated adapters whose package is installed come first (quadprog, proxsuite,
    daqp), then the other qpsolvers backends.
    """
    names = [name for name, (package, _, _) in DEDICATED.items() if _installed(package)]
    names += [b for b in _qpsolvers_backends() if b not in DEDICATED and b not in names]
    return names


def get_solver(name: str, **options: Any) -> QPSolver:
    """A new solver for ``name`` (see the module documentation), configured with ``options``.

    ``options`` are the common options of :class:`~ocra_optim.solvers.base.QPSolver`
    (``eps_abs``, ``eps_rel``, ``max_iter``, ``warm_start``, ``check_inputs``,
    ``retry_cold``, ``verbose``) and the backend's own settings.

    Raises:
        UnknownSolverError: ``name`` is not a known, installed solver; the error suggests
            close names among :func:`available_solvers`.
        InvalidValueError: an option has a bad value or the backend does not know a setting.
    """
    if not isinstance(name, str):
        raise UnknownSolverError(repr(name), available_solvers(), context="(expected a str)")
    key = name.strip().lower()
    if key.startswith(GENERIC_PREFIX):
        backend = key[len(GENERIC_PREFIX):]
        backends = _qpsolvers_backends()
        if backend not in backends:
            raise UnknownSolverError(
                name, [GENERIC_PREFIX + b for b in backends],
                context="(not in qpsolvers.available_solvers)",
            )
        return _generic(backend, options)
    if key in DEDICATED:
        package, module_name, class_name = DEDICATED[key]
        if _installed(package):
            try:
                module = importlib.import_module(f"{__package__}.{module_name}")
            except ImportError as exc:
                raise UnknownSolverError(
                    name, available_solvers(), context=f"(its package failed to import: {exc})"
                ) from exc
            cls = getattr(module, class_name)
            return cls(**options)
    if key in _qpsolvers_backends():
        return _generic(key, options)
    context = "(its package is not installed)" if key in DEDICATED else ""
    raise UnknownSolverError(name, available_solvers(), context=context)


def _generic(backend: str, options: dict[str, Any]) -> QPSolver:
    from .qpsolvers_ import QpsolversSolver

    return QpsolversSolver(backend, **options)
