"""The simulated robots drive their paths in real time and report where they are.

Each robot drives the last path it accepted from that path's first state (paths are planned
from points of interest, not from where the robot is: a new path moves it to its start); a stop
order leaves it standing where it was. :func:`report` puts every robot's
:class:`~shared.contracts.events.RobotStatus` on ``robots/<robot>/status`` once a period, at
once when a path arrives, and when a robot arrives at the end of its path.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from shared.contracts.base import validate
from shared.contracts.events import RobotPathMsg, RobotStatus
from shared.errors import InvalidInput
from shared.planning.drive import DrivenPose, pose_at

log = logging.getLogger(__name__)
STATUS_PERIOD_S = 1.0  # the default of --status-period
MIN_STATUS_PERIOD_S = 0.05
TIME_SCALE = 1.0  # the default of --time-scale: real time


def check_period(value: float) -> float:
    """``--status-period``: 0 (no reports) or at least :data:`MIN_STATUS_PERIOD_S` seconds."""
    if not math.isfinite(value) or (value != 0 and value < MIN_STATUS_PERIOD_S):
        raise InvalidInput("--status-period", f"0 (no status reports) or at least {MIN_STATUS_PERIOD_S} seconds", value)
    return value


def check_scale(value: float) -> float:
    """``--time-scale``: simulated seconds per second, above 0 (1: real time)."""
    if not math.isfinite(value) or not 0 < value <= 1000:
        raise InvalidInput("--time-scale", "simulated seconds per second, in (0, 1000] (1: real time)", value)
    return value


@dataclass
class Drive:
    """What one robot drives: its path, when it started it, where it stopped."""

    path: RobotPathMsg | None = None
    started: float = 0.0  # monotonic seconds
    stopped_at: DrivenPose | None = None  # where a stop order left it
    arrival_told: bool = False


class Drives:
    """The paths the robots of one process drive, and their status at any time (thread-safe)."""

    def __init__(
        self,
        robots: list[str],
        time_scale: float = TIME_SCALE,
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
    ) -> None:
        self.robots, self.time_scale, self.clock, self.wall = robots, time_scale, clock, wall
        self._drives = {r: Drive() for r in robots}
        self._lock = threading.Lock()
        self.changed = threading.Event()  # a robot got a new path: report at once

    def start(self, msg: RobotPathMsg) -> None:
        """``msg.robot_id`` drives ``msg`` from its start now (a stop order: it stops where it is)."""
        now = self.clock()
        with self._lock:
            d = self._drives[msg.robot_id]
            if msg.times.size == 0:
                here = self._pose(d, now)
                d.stopped_at = None if here is None else DrivenPose(here.x, here.y, here.heading, 0.0, 0.0, 0.0, False)
            else:
                d.stopped_at = None
            d.path, d.started, d.arrival_told = msg, now, False
        self.changed.set()

    def _pose(self, d: Drive, now: float) -> DrivenPose | None:
        if d.path is None or d.path.times.size == 0:
            return d.stopped_at
        return pose_at(d.path.times, d.path.poses, (now - d.started) * self.time_scale)

    def status(self, robot: str) -> RobotStatus:
        """Where ``robot`` is now and what it drives."""
        now = self.clock()
        with self._lock:
            d = self._drives[robot]
            p = self._pose(d, now)
            path = d.path
            if path is not None and path.times.size and p is not None and p.arrived:
                d.arrival_told = True
        if path is None:
            return RobotStatus(robot_id=robot, state="idle", stamp=self.wall())
        state = "stopped" if path.times.size == 0 else "arrived" if p is not None and p.arrived else "driving"
        doc = {
            "robot_id": robot,
            "state": state,
            "seq": path.seq,
            "spec_id": path.spec_id,
            "spec_version": path.spec_version,
            "stamp": self.wall(),
        }
        if p is not None:
            doc |= {"x": p.x, "y": p.y, "heading": p.heading, "progress": p.progress, "elapsed_s": p.elapsed_s}
            doc["speed"] = max(0.0, p.speed) if state == "driving" else 0.0
        return validate(RobotStatus, doc)  # a path out of the contract's ranges: InvalidInput

    def next_arrival(self) -> float | None:
        """The monotonic time of the next arrival not reported yet (None: no robot is driving)."""
        with self._lock:
            ends = [
                d.started + float(d.path.times[-1] - d.path.times[0]) / self.time_scale
                for d in self._drives.values()
                if d.path is not None and d.path.times.size and not d.arrival_told
            ]
        return min(ends, default=None)


def report(put: Callable[[str, RobotStatus], None], drives: Drives, period: float, stop: threading.Event) -> None:
    """Put every robot's status each ``period`` seconds, at once after a new path and at each
    arrival, until ``stop`` is set (then :attr:`Drives.changed` is set to wake it)."""
    while not stop.is_set():
        drives.changed.clear()
        for robot in drives.robots:
            try:
                put(robot, drives.status(robot))
            except InvalidInput as exc:  # a path whose poses are out of range: said, not fatal
                log.warning("%s: no status report: %s", robot, exc.message)
            except Exception as exc:  # the session closing under it at shutdown
                log.warning("%s: could not put its status: %s", robot, exc)
        now = drives.clock()
        wake = now + period
        arrival = drives.next_arrival()
        if arrival is not None:
            wake = min(wake, arrival + 1e-3)
        drives.changed.wait(max(0.0, wake - now))
