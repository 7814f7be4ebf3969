"""Which ``prefleet robots`` process drives a robot when several start with its id.

Each process has an instance id (its Zenoh session's id) and, while it drives its robots or is
a candidate to, holds one token per robot, ``alive/robots/<robot>/<instance>``
(:func:`shared.keys.robot_instance`). A process drives only when a liveliness query sent
after it declared its tokens shows no other process's token for any of its robots.

That is race-free on one router: of two processes that declared and then asked, the one whose
query the router answered later sees the other's token (the other's tokens were at the router
before its query). Zenoh sends a query and a declaration on different priorities, so a query
sent right after a declaration can reach the router first (seen on loopback): the deciding query
is sent :data:`SETTLE_S` after the declaration, long after it reached a router that is up.

The first to find itself alone drives; the other never does while the driver's token lives. Two
candidates that see each other settle it by the instance ids both compute: the higher one
withdraws its tokens and waits, the lower one then finds itself alone. A driver keeps its tokens
until it exits (a newcomer with a lower id waits for it), and a waiting process tries again when
the tokens it sees go away (the driver stopped or died).
"""

from __future__ import annotations

import threading
import time

import zenoh

from services.runtime import log
from shared import keys

SETTLE_S = 0.3  # from declaring its tokens to the query that decides (module docstring)
RECHECK_S = 1.0  # a waiting process asks again at least this often (besides on every token change)


class Election:
    """The candidacy of one process for its robots (module docstring)."""

    def __init__(self, session: zenoh.Session, site: str, robots: list[str], instance: str) -> None:
        self.session, self.site, self.robots, self.instance = session, site, robots, instance
        self.changed = threading.Event()
        self._tokens: list[zenoh.LivelinessToken] = []
        self._watches = [
            session.liveliness().declare_subscriber(keys.robot_instances(site, r), self._on_token) for r in robots
        ]

    def _on_token(self, _sample: zenoh.Sample) -> None:
        self.changed.set()  # only wakes the loop: what counts is the next query's answer

    def others(self) -> dict[str, list[str]]:
        """The instance ids of the other processes for each robot, as the router knows them now."""
        out: dict[str, list[str]] = {}
        for r in self.robots:
            replies = self.session.liveliness().get(keys.robot_instances(self.site, r))
            ids = {keys.last_segment(str(x.ok.key_expr)) for x in replies if x.ok is not None}
            out[r] = sorted(ids - {self.instance})
        return out

    def _declare(self) -> None:
        tokens = self.session.liveliness()
        self._tokens = [tokens.declare_token(keys.robot_instance(self.site, r, self.instance)) for r in self.robots]

    def withdraw(self) -> None:
        """Undeclare this process's tokens (it waits, or it stops)."""
        for t in self._tokens:
            t.undeclare()  # type: ignore[no-untyped-call]
        self._tokens = []

    def step(self) -> tuple[bool, dict[str, list[str]]]:
        """One round: whether this process drives now, and the other processes it saw."""
        if not self._tokens:
            others = self.others()
            if any(others.values()):
                return False, others  # someone drives or is a candidate: wait for their tokens to go
            self._declare()
        # Zenoh may send a query ahead of a declaration made just before it (they travel on
        # different priorities): the query that decides is sent once the tokens are at the router
        time.sleep(SETTLE_S)
        others = self.others()
        if not any(others.values()):
            return True, others
        if any(o < self.instance for ids in others.values() for o in ids):
            self.withdraw()  # a lower id is a candidate or drives: it goes first
        return False, others

    def run(self, stop: threading.Event) -> bool:
        """Block until this process drives its robots (True) or ``stop`` is set (False).

        The tokens stay declared once it drives (:meth:`close` undeclares them); the watches end.
        """
        waited = False
        while not stop.is_set():
            self.changed.clear()
            won, others = self.step()
            if won:
                if waited:
                    log.info("%s: the other processes stopped, driving them now", ", ".join(self.robots))
                self._unwatch()
                return True
            if not waited:
                busy = [r for r in self.robots if others[r]]
                log.warning(
                    "%s driven by another process (or by one that started with this one): waiting until it stops",
                    ", ".join(busy),
                )
                waited = True
            slices = 4
            for _ in range(slices):  # a stop is seen within RECHECK_S / slices
                if self.changed.wait(RECHECK_S / slices) or stop.is_set():
                    break
        return False

    def _unwatch(self) -> None:
        for w in self._watches:
            w.undeclare()  # type: ignore[no-untyped-call]
        self._watches = []

    def close(self) -> None:
        self._unwatch()
        self.withdraw()
