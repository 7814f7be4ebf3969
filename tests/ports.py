"""A loopback port nothing listens on, for a test's process to bind or to fail to connect to."""

from __future__ import annotations

import socket


def free_port() -> int:
    """A port of 127.0.0.1 the system just handed out and released (nothing listens on it)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
