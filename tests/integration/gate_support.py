"""A loopback TCP relay to a router that lets its clients through all at once.

:class:`Gate` holds every connection it accepts until ``count`` are open, then connects each to
the router and relays both ways: processes started together reach the router at the same instant
(their sessions open together), instead of a Python start-up apart.
"""

from __future__ import annotations

import contextlib
import socket
import threading
from types import TracebackType


class Gate:
    """Relay ``127.0.0.1:<port>`` to ``127.0.0.1:<upstream>`` once ``count`` clients connected."""

    def __init__(self, upstream: int, count: int) -> None:
        self.upstream, self.count = upstream, count
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = int(self.listener.getsockname()[1])
        self.held: list[socket.socket] = []
        self.sockets: list[socket.socket] = []
        self.opened = threading.Event()  # the clients were let through
        self._lock = threading.Lock()
        threading.Thread(target=self._accept, name="gate", daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.listener.accept()
            except OSError:
                return  # closed
            with self._lock:
                self.sockets.append(conn)
                self.held.append(conn)
                if len(self.held) < self.count and not self.opened.is_set():
                    continue
                ready, self.held = self.held, []
                self.opened.set()
            for c in ready:
                self._relay(c)

    def _relay(self, client: socket.socket) -> None:
        try:
            up = socket.create_connection(("127.0.0.1", self.upstream))
        except OSError:
            client.close()
            return
        with self._lock:
            self.sockets.append(up)
        for a, b in ((client, up), (up, client)):
            threading.Thread(target=self._pump, args=(a, b), name="gate-pump", daemon=True).start()

    @staticmethod
    def _pump(src: socket.socket, dst: socket.socket) -> None:
        try:
            while data := src.recv(65536):
                dst.sendall(data)
        except OSError:
            pass
        for s in (src, dst):  # one side gone (a process killed): the other sees it at once
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)

    def close(self) -> None:
        self.listener.close()
        with self._lock:
            for s in self.sockets:
                s.close()

    def __enter__(self) -> Gate:
        return self

    def __exit__(self, *exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.close()
