"""Robot paths on the bus: publish a path when it changes, and remember the last one per robot."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import zenoh
from prometheus_client import CollectorRegistry, Counter

from shared import keys
from shared.planning.task import PlanResult
from shared.wire import RobotPath


class RobotPublisher:
    """Puts each robot's path on ``.../robots/<robot_id>/path``; an unchanged path is not re-sent."""

    def __init__(self, session: zenoh.Session, site: str, registry: CollectorRegistry | None = None) -> None:
        self.session, self.site = session, site
        self._marks: dict[str, tuple[str, int, str, float]] = {}
        self._last: dict[str, dict[str, Any]] = {}
        self._guard = threading.Lock()
        self._count = (
            Counter("prefleet_robot_path_updates", "Robot path updates published", registry=registry)
            if registry
            else None
        )

    def publish(
        self, robot_id: str, spec_id: str, version: int, result: PlanResult, reason: str
    ) -> dict[str, Any] | None:
        """Send ``result`` to ``robot_id`` unless it already drives that path; the record when sent."""
        mark = (spec_id, version, result.task_id, round(result.cost, 9))
        with self._guard:
            if self._marks.get(robot_id) == mark:
                return None
            msg = RobotPath(robot_id, spec_id, version, result.task_id, result.arrival, result.poses, reason)
            self.session.put(keys.robot_path(self.site, robot_id), msg.to_wire())
            self._marks[robot_id] = mark
            record = self._last[robot_id] = {
                "robot_id": robot_id,
                "spec_id": spec_id,
                "spec_version": version,
                "task_id": result.task_id,
                "duration_s": float(result.travel_time),
                "reason": reason,
                "published_at": time.time(),
                "poses": np.round(result.poses[:, :2], 3).tolist(),
            }
        if self._count is not None:
            self._count.inc()
        return record

    def paths(self) -> list[dict[str, Any]]:
        """The last path sent to each robot, by robot id."""
        with self._guard:
            return [self._last[r] for r in sorted(self._last)]
