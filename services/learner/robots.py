"""Robot paths on the bus: publish a path when it changes, and remember the last one per robot."""

from __future__ import annotations

import threading
import time

import numpy as np
import zenoh
from prometheus_client import CollectorRegistry, Counter

from shared import keys
from shared.contracts.base import encode
from shared.contracts.events import RobotNotice, RobotPathMsg
from shared.contracts.learner import RobotRecord
from shared.planning.task import PlanResult


class RobotPublisher:
    """The robot sink: puts each robot's path on ``.../robots/<robot_id>/path`` (an unchanged path
    is not re-sent) and a notice on ``.../events/robot/<robot_id>`` for server push."""

    def __init__(self, session: zenoh.Session, site: str, registry: CollectorRegistry | None = None) -> None:
        self.session, self.site = session, site
        self._marks: dict[str, tuple[str, int, str, float]] = {}
        self._last: dict[str, RobotRecord] = {}
        self._guard = threading.Lock()
        self._count = (
            Counter("prefleet_robot_path_updates", "Robot path updates published", registry=registry)
            if registry
            else None
        )

    def publish(self, robot_id: str, spec_id: str, version: int, result: PlanResult, reason: str) -> None:
        """Send ``result`` to ``robot_id`` unless it already drives that path."""
        mark = (spec_id, version, result.task_id, round(result.cost, 9))
        with self._guard:
            if self._marks.get(robot_id) == mark:
                return
            msg = RobotPathMsg(
                robot_id=robot_id,
                spec_id=spec_id,
                spec_version=version,
                task_id=result.task_id,
                times=result.arrival,
                poses=result.poses,
                reason=reason,
            )
            self.session.put(keys.robot_path(self.site, robot_id), encode(msg))
            self._marks[robot_id] = mark
            record = self._last[robot_id] = RobotRecord(
                robot_id=robot_id,
                spec_id=spec_id,
                spec_version=version,
                task_id=result.task_id,
                duration_s=float(result.travel_time),
                reason=reason,
                published_at=time.time(),
                poses=np.round(result.poses[:, :2], 3).tolist(),
            )
        if self._count is not None:
            self._count.inc()
        self.session.put(keys.learner_event(self.site, "robot", robot_id), encode(RobotNotice(robot=record)))

    def paths(self) -> list[RobotRecord]:
        """The last path sent to each robot, by robot id."""
        with self._guard:
            return [self._last[r] for r in sorted(self._last)]
