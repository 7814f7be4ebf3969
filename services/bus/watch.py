"""Whether a process has its bus router, said in its log.

Zenoh reconnects a client by itself and says nothing: a service whose router went away, or
whose login the restarted router refuses (after a password rotation), logged nothing at all,
while the gateway answered 503 naming the services it could not reach. :class:`RouterWatch`
logs a warning when the last router goes, a line when one is back, and, while there is none,
a reminder after ``still_s`` and then every ``again_s`` seconds saying what to check.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence

import zenoh

log = logging.getLogger("prefleet")
STILL_S = 10.0  # no router this long: say what to check
AGAIN_S = 60.0  # and again this often while there is none


class RouterWatch:
    """Follow the session's transports to routers and log their loss and return.

    Parameters
    ----------
    session:
        The process's Zenoh session (a client of its routers).
    endpoints:
        Where it connects (``--connect``), named in the log lines.
    still_s, again_s:
        When to remind while no router is connected: after ``still_s``, then every ``again_s``.
    on_return:
        Called (on a thread of its own) when a router is connected again after the last one went:
        what the process missed meanwhile (announcements) it can catch up on then.
    """

    def __init__(
        self,
        session: zenoh.Session,
        endpoints: Sequence[str],
        *,
        still_s: float = STILL_S,
        again_s: float = AGAIN_S,
        on_return: Callable[[], object] | None = None,
    ) -> None:
        self._where = ", ".join(endpoints) or "its routers"
        self._on_return = on_return
        self._still_s, self._again_s = still_s, again_s
        self._lock = threading.Lock()
        self._routers: set[str] = set()
        self._lost_at: float | None = None
        self._closed = False
        self._wake = threading.Event()
        # history: the routers connected now arrive as events first, so none is missed in between
        self._listener = session.info.declare_transport_events_listener(self._on_event, history=True)
        self._thread = threading.Thread(target=self._remind, name="router-watch", daemon=True)
        self._thread.start()

    @property
    def connected(self) -> bool:
        with self._lock:
            return bool(self._routers)

    def _on_event(self, event: zenoh.TransportEvent) -> None:
        if event.transport.whatami != zenoh.WhatAmI.ROUTER:
            return
        zid, now = str(event.transport.zid), time.monotonic()
        back = False
        with self._lock:
            if event.kind == zenoh.SampleKind.PUT:
                self._routers.add(zid)
                if self._lost_at is not None:
                    log.info("bus: connected to the router again (%s) after %.1f s", self._where, now - self._lost_at)
                    self._lost_at, back = None, True
            else:
                self._routers.discard(zid)
                if not self._routers and self._lost_at is None:
                    self._lost_at = now
                    log.warning("bus: lost the router (%s); reconnecting", self._where)
        self._wake.set()
        if back and self._on_return is not None:  # never block Zenoh's callback
            threading.Thread(target=self._on_return, name="router-back", daemon=True).start()

    def _remind(self) -> None:
        reminded = 0.0  # seconds without a router when the last reminder was logged
        while True:
            with self._lock:
                lost = None if self._lost_at is None else time.monotonic() - self._lost_at
            if lost is None:
                reminded, timeout = 0.0, None
            else:
                due = self._still_s if reminded == 0.0 else reminded + self._again_s
                if lost >= due:
                    log.warning(
                        "bus: still no router at %s after %.0f s: is it up, and does it accept this process's"
                        " --credentials (password and CA of its secrets folder)? After a password rotation a"
                        " service logs in again only once restarted with its new credentials file",
                        self._where,
                        lost,
                    )
                    reminded, due = lost, lost + self._again_s
                timeout = due - lost
            self._wake.wait(timeout)
            self._wake.clear()
            if self._closed:
                return

    def close(self) -> None:
        self._closed = True
        self._wake.set()
        self._listener.undeclare()  # type: ignore[no-untyped-call]
        self._thread.join(timeout=2)
