"""Errors of the client side (all :class:`~ocra_utils.OcraError`)."""

from __future__ import annotations

from typing import Any

from ocra_utils import OcraError

__all__ = ["RemoteError", "ServerUnavailableError"]


class ServerUnavailableError(OcraError, ConnectionError):
    """No server answered (none running, wrong namespace or endpoint, refused credentials)."""


class RemoteError(OcraError):
    """The server answered a request with an error reply.

    Attributes:
        error_type: the server-side error class (``UnknownTaskError``, ``ProtocolError``...).
        message: what was wrong and what was expected.
        details: extra fields of the reply's ``error`` object (``problems`` of a task set...).
    """

    def __init__(self, error_type: str, message: str, details: dict[str, Any] | None = None,
                 op: str = "") -> None:
        self.error_type = error_type
        self.message = message
        self.details = details or {}
        self.op = op
        where = f"{op}: " if op else ""
        super().__init__(f"{where}{error_type}: {message}")
