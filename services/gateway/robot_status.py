"""The last status report each robot put on the bus (``robots/<robot>/status``), kept in memory.

The router lets a robots bus user put the status of its own robots only, so the robot id in the
key is authenticated; a report whose payload names another robot, or that cannot be read, is
dropped and counted (``prefleet_gateway_robot_status_dropped_total{reason}``). A report is
kept with the time it was received: ``GET /fleet/robots`` shows its age, so a robot that went
quiet is seen as such. The reports heard since the last push (:meth:`RobotStatuses.fresh`) go to
the open event streams together, at most every :data:`PUSH_S` seconds: a hundred robots reporting
once a second are two events a second per page, not a hundred.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from prometheus_client import Counter
from prometheus_client.metrics_core import Metric

from shared import keys
from shared.contracts.base import decode
from shared.contracts.events import RobotStatus

log = logging.getLogger(__name__)
DROP_REASONS = ("garbled", "robot_id")
PUSH_S = 0.5


@dataclass(frozen=True)
class Heard:
    """A robot's last status and when the gateway received it."""

    status: RobotStatus
    received_at: float  # wall clock, seconds since the epoch
    received: float  # monotonic, for its age


class RobotStatuses:
    """Each robot's last status report (thread-safe: Zenoh's threads write, routes read)."""

    def __init__(self, clock: Callable[[], float] = time.monotonic, wall: Callable[[], float] = time.time) -> None:
        self.clock, self.wall = clock, wall
        self.dropped = Counter(
            "prefleet_gateway_robot_status_dropped",
            "Robot status reports dropped: garbled, or naming another robot than their key",
            ["reason"],
            registry=None,
        )
        for reason in DROP_REASONS:
            self.dropped.labels(reason)
        self._last: dict[str, Heard] = {}
        self._fresh: set[str] = set()  # robots heard since the last push
        self._lock = threading.Lock()

    def receive(self, key: str, payload: bytes) -> RobotStatus | None:
        """Keep the report put on ``key``; None (and counted) when it is dropped."""
        robot = keys.last_segment(key, 2)
        try:
            status = decode(payload, RobotStatus)
        except Exception as exc:  # a garbled report is dropped, never fatal
            self.dropped.labels("garbled").inc()
            log.warning("ignored a robot status on %s: %s", key, exc)
            return None
        if status.robot_id != robot:
            self.dropped.labels("robot_id").inc()
            log.warning("ignored a robot status on %s naming robot %s", key, status.robot_id)
            return None
        with self._lock:
            self._last[robot] = Heard(status, self.wall(), self.clock())
            self._fresh.add(robot)
        return status

    def fresh(self) -> list[dict[str, object]]:
        """The last report of each robot heard since the previous call, with its age, in robot id
        order: one ``robot-status`` push (``{"robots": [...]}``); empty when none was heard."""
        now = self.clock()
        with self._lock:
            heard, self._fresh = sorted(self._fresh), set()
            last = [(r, self._last[r]) for r in heard]
        return [
            {"robot_id": r, "status": h.status.model_dump(mode="json"), "status_age_s": max(0.0, now - h.received)}
            for r, h in last
        ]

    def last(self) -> dict[str, tuple[RobotStatus, float]]:
        """Each robot heard: its last status and that report's age in seconds."""
        now = self.clock()
        with self._lock:
            return {r: (h.status, max(0.0, now - h.received)) for r, h in self._last.items()}

    def collect(self) -> Iterable[Metric]:
        return self.dropped.collect()
