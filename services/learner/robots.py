"""Robot paths on the bus: publish a path when it changes, remember the last one per robot, and
keep that memory in spec_store so that it survives a restart of the learner.

A robot told to stop (taken off the fleet document, or its task cannot be planned under a new
version) gets a path without poses whose reason says why. Every message to a robot carries a
``seq`` higher than the one before (:func:`next_seq`), so a robot drops a stale one. Each record
names the learning session that sent it, if one did (a session's release looks for the robots
still on its paths). A robot asks
``.../learner/robots/current/<robot_id>`` for the path it should drive now (on start, say); the
fleet view (``robots/paths``) lists every robot's last path. Records are written to spec_store
by a background writer in batches, in the order they were published, so that a fan-out to a
thousand robots is not held up by a thousand store writes.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable

import numpy as np
import zenoh
from prometheus_client import CollectorRegistry, Counter

from shared import keys
from shared.contracts import store as st
from shared.contracts.base import encode
from shared.contracts.common import RobotPathMsg
from shared.contracts.events import RobotNotice
from shared.contracts.learner import RobotRecord
from shared.contracts.planner import StyleRef
from shared.planning.task import PlanResult

log = logging.getLogger(__name__)
BATCH = 500


def mark_of(spec_id: str, version: int, result: PlanResult, session: str | None = None) -> str:
    """What a path was planned for, and by which session: the same mark again means the robot
    drives that path already (a session sending a robot the fleet's path makes it the session's)."""
    mark = f"{spec_id}@{version}:{result.task_id}:{round(float(result.cost), 9)!r}"
    return mark if session is None else f"session {session}: {mark}"


def next_seq(last: int, now_s: float) -> int:
    """The seq of a robot's next message: above its ``last`` one, and at least the learner's clock
    in milliseconds, so that it still rises after a restart that lost the last stored record (as
    long as the clock did not go back by more than what was lost)."""
    return max(last + 1, int(now_s * 1000))


def record_of(stored: st.StoredRobotPath, held_by: str | None = None) -> RobotRecord:
    p = stored.path
    return RobotRecord(
        robot_id=p.robot_id,
        spec_id=p.spec_id,
        spec_version=p.spec_version,
        task_id=p.task_id,
        duration_s=float(p.times[-1]) if p.times.size else 0.0,
        reason=p.reason,
        published_at=stored.published_at,
        poses=np.round(p.poses[:, :2], 3).tolist(),
        held_by=held_by,
        seq=p.seq,
        style=stored.style,
    )


class RobotPublisher:
    """The robot sink: puts each robot's path on ``.../robots/<robot_id>/path`` (an unchanged path
    is not re-sent) and a notice on ``.../events/robot/<robot_id>`` for server push.

    ``persist`` stores a batch of records (spec_store's ``robots/put``); :meth:`load` gives the
    publisher the stored ones back after a restart.
    """

    def __init__(
        self,
        session: zenoh.Session,
        site: str,
        registry: CollectorRegistry | None = None,
        persist: Callable[[list[st.StoredRobotPath]], object] | None = None,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.session, self.site, self._clock = session, site, clock
        # the session holding a robot, for the notices of the paths sessions send (the fleet's
        # paths never go to a held robot); the learner sets it to its sessions' holders
        self.holder: Callable[[str], str | None] = lambda robot_id: None
        self._stored: dict[str, st.StoredRobotPath] = {}
        self._guard = threading.Lock()
        self._persist = persist
        self._outbox: queue.Queue[st.StoredRobotPath | threading.Event] = queue.Queue()
        self._writer: threading.Thread | None = None
        if persist is not None:
            self._writer = threading.Thread(target=self._write, name="robot-paths", daemon=True)
            self._writer.start()
        self._count = (
            Counter("prefleet_robot_path_updates", "Robot path updates published", registry=registry)
            if registry
            else None
        )

    def load(self, stored: list[st.StoredRobotPath]) -> None:
        """Take back the records stored before a restart (newer ones in memory win)."""
        with self._guard:
            for s in stored:
                mine = self._stored.get(s.path.robot_id)
                if mine is None or mine.published_at < s.published_at:
                    self._stored[s.path.robot_id] = s

    def publish(
        self,
        robot_id: str,
        spec_id: str,
        version: int,
        result: PlanResult,
        reason: str,
        *,
        session: str | None = None,
        style: StyleRef | None = None,
    ) -> bool:
        """Send ``result`` to ``robot_id`` unless it already drives that path (then False);
        ``session``: the learning session sending it (None: the fleet); ``style``: the robot type's
        driving style it was planned on (None: the version's own lattice)."""
        msg = RobotPathMsg(
            robot_id=robot_id,
            spec_id=spec_id,
            spec_version=version,
            task_id=result.task_id,
            times=result.arrival,
            poses=result.poses,
            reason=reason,
        )
        return self._send(msg, mark_of(spec_id, version, result, session), session, style)

    def withdraw(self, robot_id: str, spec_id: str, version: int, reason: str) -> bool:
        """Tell ``robot_id`` to stop: a path without poses and the reason (once while the reason
        holds: False when it was told so already)."""
        msg = RobotPathMsg(
            robot_id=robot_id,
            spec_id=spec_id,
            spec_version=version,
            task_id="",
            times=np.zeros(0),
            poses=np.zeros((0, 4)),
            reason=reason,
        )
        return self._send(msg, f"stop:{spec_id}@{version}:{reason}")

    def _send(self, msg: RobotPathMsg, mark: str, session: str | None = None, style: StyleRef | None = None) -> bool:
        robot_id, mark = msg.robot_id, mark[:400]
        with self._guard:
            last = self._stored.get(robot_id)
            if last is not None and last.mark == mark:
                return False
            # Never before the robot's last message: spec_store keeps a robot's latest record by this
            # time, so with a clock set back it would keep the older one and answer it after a restart.
            now = self._clock() if last is None else max(self._clock(), last.published_at)
            msg = msg.model_copy(update={"seq": next_seq(last.path.seq if last is not None else 0, now)})
            stored = st.StoredRobotPath(path=msg, published_at=now, mark=mark, session=session, style=style)
            self._stored[robot_id] = stored
            # BLOCK: a robot's path is never dropped when the link is busy (a fan-out to many robots);
            # the default congestion control drops samples that do not fit the queue.
            self.session.put(
                keys.robot_path(self.site, robot_id), encode(msg), congestion_control=zenoh.CongestionControl.BLOCK
            )
        if self._persist is not None:
            self._outbox.put(stored)
        if self._count is not None:
            self._count.inc()
        held_by = self.holder(robot_id) if session is not None else None
        notice = RobotNotice(robot=record_of(stored, held_by))
        self.session.put(keys.learner_event(self.site, "robot", robot_id), encode(notice))
        return True

    def current(self, robot_id: str) -> RobotPathMsg | None:
        """The path ``robot_id`` should drive now (None: it was never sent one)."""
        with self._guard:
            s = self._stored.get(robot_id)
        return s.path if s is not None else None

    def sent_by(self, robot_id: str) -> str | None:
        """The learning session that sent ``robot_id`` its last path (None: the fleet, or nothing)."""
        with self._guard:
            s = self._stored.get(robot_id)
        return s.session if s is not None else None

    def driven(self, robot_id: str) -> tuple[str, int] | None:
        """The spec and version of ``robot_id``'s last message (None: it was never sent one)."""
        p = self.current(robot_id)
        return None if p is None else (p.spec_id, p.spec_version)

    def paths(self, held: dict[str, str] | None = None) -> list[RobotRecord]:
        """The last path sent to each robot, by robot id (``held``: robot id to the session
        holding it, for the records' ``held_by``)."""
        with self._guard:
            stored = [self._stored[r] for r in sorted(self._stored)]
        held = held or {}
        return [record_of(s, held.get(s.path.robot_id)) for s in stored]

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until every record published so far is stored (tests, shutdown)."""
        if self._writer is None:
            return True
        done = threading.Event()
        self._outbox.put(done)
        return done.wait(timeout)

    def _write(self) -> None:
        assert self._persist is not None
        while True:
            items = [self._outbox.get()]
            while len(items) < BATCH:
                try:
                    items.append(self._outbox.get_nowait())
                except queue.Empty:
                    break
            latest = {s.path.robot_id: s for s in items if isinstance(s, st.StoredRobotPath)}
            if latest:  # a robot's newest record is enough
                try:
                    self._persist(list(latest.values()))
                except Exception:  # the store is down: the paths stay in memory and answer robots
                    log.exception("could not store %d robot path record(s)", len(latest))
            for marker in items:
                if isinstance(marker, threading.Event):
                    marker.set()
