"""A loopback port nothing listens on, for a test's process to bind or to fail to connect to.

:func:`free_port` releases the port it hands out, so another test (or process) may bind it before
the test's own server does: :func:`on_a_free_port` starts a server again on a fresh port when it
says its port was taken (:func:`taken`: its error or its log), instead of failing the test.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")
ATTEMPTS = 5


class PortTaken(Exception):
    """Raised by a start function of :func:`on_a_free_port`: the port was bound by someone else."""


def free_port() -> int:
    """A port of 127.0.0.1 the system just handed out and released (nothing listens on it)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def taken(text: str) -> bool:
    """Whether an error or a log says a port was in use (the OS's words, Zenoh's and prefleet's)."""
    return "address already in use" in text.lower()


def on_a_free_port(start: Callable[[int], T], attempts: int = ATTEMPTS) -> T:
    """``start(port)`` on a port :func:`free_port` handed out; again on a fresh one while ``start``
    raises :class:`PortTaken` (at most ``attempts`` in all, then the last :class:`PortTaken`)."""
    for _ in range(attempts - 1):
        try:
            return start(free_port())
        except PortTaken:
            continue
    return start(free_port())
