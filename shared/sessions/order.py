"""The order of a spec's fleet paths: one send of a spec's robots at a time, never onto an older
version than one its robots were sent already.

Every path the fleet sends robots of a spec goes out under that spec's lock
(:meth:`FleetOrder.specs`): a re-plan after a new version, a session's release sending its
robots back to their fleet tasks, an accept, a new fleet document. Each takes the spec's
latest version under the lock, so a send that planned on an older version cannot follow
one that planned on a newer version. :meth:`FleetOrder.catch_up` re-plans the robots whose
last path is on an older version than their spec's latest (a version announced while the
learner was down, or cut off from its router).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import ExitStack, contextmanager
from typing import TYPE_CHECKING

from shared.contracts.store import FleetDoc
from shared.sessions.fleet import Sent, plan_fleet, send_planned

if TYPE_CHECKING:
    from shared.sessions.service import SessionService

log = logging.getLogger(__name__)


class FleetOrder:
    """The per-spec locks of the fleet's sends and the newest version each spec's robots were sent.

    ``waiting`` is called with a spec id when a send has to wait for another send of that spec
    (a hook for tests that provoke two sends crossing).
    """

    def __init__(self, service: SessionService) -> None:
        self.s = service
        self._locks: dict[str, threading.Lock] = {}
        self._newest: dict[str, int] = {}
        self._guard = threading.Lock()
        self.waiting: Callable[[str], None] = lambda spec_id: None

    @contextmanager
    def specs(self, spec_ids: Iterable[str]) -> Iterator[None]:
        """Hold the locks of ``spec_ids`` (taken in sorted order, so two blocks never deadlock).

        Taken before :meth:`~shared.sessions.lifecycle.SessionLifecycle.sending`, never inside it.
        """
        with ExitStack() as stack:
            for spec_id in sorted(set(spec_ids)):
                with self._guard:
                    lock = self._locks.setdefault(spec_id, threading.Lock())
                if not lock.acquire(blocking=False):
                    self.waiting(spec_id)
                    lock.acquire()
                stack.callback(lock.release)
            yield

    def newest(self, spec_id: str) -> int:
        """The newest version of ``spec_id`` its robots were sent paths on (0: none yet)."""
        with self._guard:
            return self._newest.get(spec_id, 0)

    def sent(self, spec_id: str, version: int) -> None:
        """Note that robots of ``spec_id`` were sent (or drive) paths on ``version``."""
        with self._guard:
            self._newest[spec_id] = max(version, self._newest.get(spec_id, 0))

    def replan(self, spec_id: str, version: int | None = None) -> Sent:
        """Plan every robot assigned to ``spec_id`` on its latest (or given) version and send the
        changes, except to the robots a session holds (named in :attr:`Sent.held`); a version
        older than one its robots were sent is skipped (two versions written back to back are
        announced to two threads, and the older one's paths must not follow the newer one's).

        Raises
        ------
        Unavailable
            The store or the planners did not answer: nothing was sent.
        """
        with self.specs([spec_id]):
            doc = FleetDoc(assignments=self.s.specs.assignments())
            if not any(a.spec_id == spec_id for a in doc.assignments):
                return Sent()
            v = self.s.specs.version(spec_id, version)
            if v.version < (done := self.newest(spec_id)):
                log.info("spec %s version %d: its robots drive version %d already", spec_id, v.version, done)
                return Sent()
            planned = plan_fleet(doc, v, self.s.planners)
            with self.s.lifecycle.sending() as held:
                sent = send_planned(planned, self.s.robots, held=held)
            self.sent(spec_id, v.version)
        for robot_id, session_id in sent.held.items():
            log.info(
                "spec %s version %d: robot %s not re-planned: session %s holds it",
                spec_id,
                v.version,
                robot_id,
                session_id,
            )
        return sent

    def behind(self) -> dict[str, int]:
        """Each spec of the fleet document with a robot no session holds whose last path is not on
        the spec's latest version (an older one, another spec's, or none), with that version, in
        the document's order. Notes the versions the robots drive (:meth:`sent`) on the way, so
        that an old announcement arriving after a restart does not move them back."""
        assignments = self.s.specs.assignments()
        held = self.s.lifecycle.held()
        out: dict[str, int] = {}
        for spec_id in dict.fromkeys(a.spec_id for a in assignments):
            latest = self.s.specs.version(spec_id).version
            late = False
            for a in assignments:
                if a.spec_id != spec_id:
                    continue
                driven = self.s.robots.driven(a.robot_id)
                if driven is not None and driven[0] == spec_id:
                    self.sent(spec_id, min(driven[1], latest))
                late = late or (a.robot_id not in held and (driven is None or driven != (spec_id, latest)))
            if late:
                out[spec_id] = latest
        return out

    def catch_up(self) -> dict[str, Sent]:
        """Re-plan, once and in the fleet document's order, each spec some robot is behind on
        (:meth:`behind`) on that spec's latest version; returns what each re-plan sent.

        Raises
        ------
        Unavailable
            The store or the planners did not answer: the specs not re-planned yet wait for a retry.
        """
        done: dict[str, Sent] = {}
        for spec_id, version in self.behind().items():
            sent = self.replan(spec_id, version)
            if sent.paths or sent.stops:
                log.info(
                    "spec %s version %d: caught up robots %s on a version written while the learner missed it",
                    spec_id,
                    version,
                    ", ".join(sent.paths + sent.stops),
                )
            done[spec_id] = sent
        return done
