"""Zenoh sessions for servers and clients: loopback-only defaults, config files on top.

The defaults keep everything on this machine: the server is a zenoh *peer* that listens on
``tcp/127.0.0.1:7447`` only, with multicast scouting off; a client is a zenoh *client*
that connects to that endpoint. A zenoh configuration file (JSON5, the format of zenoh's
``DEFAULT_CONFIG.json5``) replaces the defaults: that is how TLS, user/password
authentication, routers and other machines are set up. Explicit ``listen`` / ``connect``
arguments still win over the file.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import threading
import weakref
from collections.abc import Sequence
from typing import Any

import zenoh

from ocra_utils import InvalidValueError

__all__ = ["DEFAULT_ENDPOINT", "client_config", "close_before_exit", "open_session",
           "server_config"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
#: batches zenoh may queue per link for the priority of requests and replies
#: (``interactive_high``; zenoh's default is 2). Requests and replies travel with
#: congestion control DROP (docs/protocol.md): a message that finds its queue full for
#: 1 ms is dropped. Each reply is two messages (the reply and its end); when zenoh's sending
#: thread did not get a core for a millisecond (a busy 2-core machine), two slots filled and
#: a reply was lost: measured, each of 4 fuzz runs of 12 000 requests lost one on a loaded
#: machine, none of 3 with 16 slots (tests/coms/test_lost_replies.py). A full queue of 16
#: means a link that does not drain: dropping then is right.
REQUEST_QUEUE = 16


def _endpoints(value: str | Sequence[str] | None) -> list[str] | None:
    if value is None:
        return None
    items = [value] if isinstance(value, str) else list(value)
    for e in items:
        if not isinstance(e, str) or "/" not in e:
            raise InvalidValueError(f"endpoint {e!r}: expected PROTOCOL/ADDRESS, e.g. "
                                    f"{DEFAULT_ENDPOINT!r}")
    return items


def _base(config_file: str | os.PathLike | None) -> tuple[zenoh.Config, bool]:
    if config_file is None:
        return zenoh.Config(), False
    path = os.fspath(config_file)
    if not os.path.isfile(path):
        raise InvalidValueError(f"zenoh config {path!r}: no such file; expected a JSON5 "
                                "zenoh configuration")
    return zenoh.Config.from_file(path), True


def _config(mode: str, key: str, endpoints: str | Sequence[str] | None,
            config_file: str | os.PathLike | None) -> zenoh.Config:
    """The file's config, or a ``mode`` one with scouting off on the loopback endpoint;
    explicit ``endpoints`` set ``key`` (``listen`` or ``connect``) in either case."""
    conf, from_file = _base(config_file)
    eps = _endpoints(endpoints)
    if not from_file:
        conf.insert_json5("mode", json.dumps(mode))
        conf.insert_json5("scouting/multicast/enabled", "false")
        eps = eps or [DEFAULT_ENDPOINT]
    if eps is not None:
        conf.insert_json5(f"{key}/endpoints", json.dumps(eps))
    queue = "transport/link/tx/queue/size/interactive_high"
    if json.loads(conf.get_json(queue)) < REQUEST_QUEUE:  # a file's larger value stays
        conf.insert_json5(queue, str(REQUEST_QUEUE))
    return conf


def server_config(listen: str | Sequence[str] | None = None,
                  config_file: str | os.PathLike | None = None) -> zenoh.Config:
    """A peer config: ``listen`` (default loopback only) and scouting off, or the file's."""
    return _config("peer", "listen", listen, config_file)


def client_config(connect: str | Sequence[str] | None = None,
                  config_file: str | os.PathLike | None = None) -> zenoh.Config:
    """A client config that connects to ``connect`` (default the loopback server)."""
    return _config("client", "connect", connect, config_file)


def open_session(conf: zenoh.Config) -> zenoh.Session:
    """``zenoh.open`` with a clear error when no peer can be reached or auth fails."""
    from .errors import ServerUnavailableError

    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        raise ServerUnavailableError(f"could not open a zenoh session: {exc}; expected a "
                                     "server (or router) listening on the configured "
                                     "endpoints, and matching TLS/credentials") from None


def close_before_exit(owner: Any) -> None:
    """Call ``owner.close()`` when the interpreter exits, *before* it joins its threads.

    zenoh runs each callback subscriber on a thread of its own that ends only when its
    session closes, and the interpreter waits for those threads before it runs ``atexit``
    hooks: a script that ended without closing its client hung there for ever (measured:
    3 of 3 such scripts; the server has such a subscriber too).
    ``threading._register_atexit`` (CPython 3.9+, the hook ``concurrent.futures`` uses)
    runs before that wait; ``atexit`` is the fallback. Only a weak reference is kept: an
    owner collected before exit is skipped.
    """
    ref = weakref.ref(owner)

    def close() -> None:
        obj = ref()
        if obj is not None:
            with contextlib.suppress(Exception):  # exiting: nothing is left to tell
                obj.close()

    register = getattr(threading, "_register_atexit", atexit.register)
    with contextlib.suppress(RuntimeError):  # already shutting down: too late, and moot
        register(close)
