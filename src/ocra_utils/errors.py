"""The project's error hierarchy.

Every error a user can provoke with bad input is an :class:`OcraError`, so a caller
(a server, a client, a script) can catch one type and still know what went wrong. Each
message says what was wrong *and* what was expected; names that were not found come
with close matches.

Hierarchy::

    OcraError
    ├── ShapeError          (also ValueError)  an array has the wrong shape
    ├── InvalidValueError   (also ValueError)  NaN/inf, negative gain, out-of-range value
    ├── UnknownNameError    (also KeyError)    unknown frame, joint, task, solver...
    │   ├── UnknownFrameError
    │   ├── UnknownJointError
    │   ├── UnknownTaskError
    │   └── UnknownSolverError
    ├── DuplicateNameError  (also ValueError)  a name that is already taken
    ├── ModelError                             a robot model that cannot be loaded/used
    ├── SolverError                            a QP backend failed or is missing
    ├── TaskSetError        (also ValueError)  a bad XML task set (file:line: message)
    └── ProtocolError       (also ValueError)  a malformed message on the wire
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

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
    "close_matches",
]


class OcraError(Exception):
    """Base class of every error raised on purpose by this project."""


class ShapeError(OcraError, ValueError):
    """An array argument does not have the expected shape."""


class InvalidValueError(OcraError, ValueError):
    """A value is not finite, negative where it must not be, or out of range."""


def close_matches(name: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """Return up to ``n`` names of ``candidates`` that look like ``name``."""
    pool = list(candidates)
    found = difflib.get_close_matches(name, pool, n=n, cutoff=0.5)
    if not found:
        low = name.lower()
        found = [c for c in pool if low and (low in c.lower() or c.lower() in low)][:n]
    return found


class UnknownNameError(OcraError, KeyError):
    """A name (frame, joint, task, solver...) that does not exist.

    Attributes:
        name: the name that was asked for.
        kind: what sort of thing it should have named ("frame", "joint"...).
        suggestions: close matches among the names that do exist.
    """

    kind = "name"

    def __init__(self, name: str, candidates: Iterable[str] = (), context: str = "") -> None:
        self.name = name
        if isinstance(name, str):
            self.suggestions = close_matches(name, candidates)
            msg = f"unknown {self.kind} {name!r}"
        else:  # no name at all: say what came, suggest nothing
            self.suggestions = []
            msg = f"unknown {self.kind}: got a {type(name).__name__}, not a name"
        if context:
            msg += f" {context}"
        if self.suggestions:
            msg += "; did you mean " + ", ".join(repr(s) for s in self.suggestions) + "?"
        else:
            msg += f"; expected the name of an existing {self.kind}"
        self.message = msg
        super().__init__(msg)

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return self.message


class UnknownFrameError(UnknownNameError):
    """A frame name that the robot model does not have."""

    kind = "frame"


class UnknownJointError(UnknownNameError):
    """A joint name that the robot model does not have."""

    kind = "joint"


class UnknownTaskError(UnknownNameError):
    """A task name that the controller does not have."""

    kind = "task"


class UnknownSolverError(UnknownNameError):
    """A QP solver name that is not installed or not known."""

    kind = "solver"


class DuplicateNameError(OcraError, ValueError):
    """A name that is already taken (two tasks with the same name...)."""


class ModelError(OcraError):
    """A robot model that cannot be loaded or does not fit its use."""


class SolverError(OcraError):
    """A QP backend that failed in a way the controller cannot recover from."""


class TaskSetError(OcraError, ValueError):
    """A bad XML task set.

    Attributes:
        source: the file name (or ``"<string>"``).
        line: the 1-based line of the offending element, or ``None``.
        problems: every problem found, as ``file:line: message`` strings.
    """

    def __init__(
        self, message: str, source: str = "<string>", line: int | None = None,
        problems: list[str] | None = None,
    ) -> None:
        self.source = source
        self.line = line
        where = f"{source}:{line}" if line is not None else source
        self.problems = problems or [f"{where}: {message}"]
        super().__init__("\n".join(self.problems))


class ProtocolError(OcraError, ValueError):
    """A malformed message on the wire (bad JSON, missing field, wrong type)."""
