"""The learner on the bus: the session application of :mod:`shared.sessions` wired to real adapters.

Adapters: spec_store's event logs and spec versions (typed calls), the planner pool (one
:class:`~services.planner.dispatcher.PoolPlanner` per spec version), robot paths and change
notices (Zenoh publications). Robots assigned in the fleet document are re-planned when a new
version of their specification is announced.
"""

from __future__ import annotations

import logging
import threading
import uuid
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Any

import zenoh
from prometheus_client import CollectorRegistry, Counter, Gauge

from services.bus.rpc import BusClient
from services.learner.robots import RobotPublisher
from services.planner.dispatcher import PoolPlanner, WorkerPool
from shared import keys
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import Contract, decode, encode
from shared.contracts.common import LatticeSettings
from shared.contracts.events import SessionNotice, SpecAnnouncement
from shared.errors import NotFound
from shared.learning import defaults, registry
from shared.sessions.fleet import replan_assignments
from shared.sessions.service import SessionService

log = logging.getLogger(__name__)


class StoreEvents:
    """The event-log port on spec_store."""

    def __init__(self, store: BusClient) -> None:
        self.store = store

    def append(self, session_id: str, idem_key: str, kind: str, body: bytes) -> bool:
        req = st.LogAppend(session_id=session_id, idem_key=idem_key, kind=kind, body=body)
        return self.store(ops.LOG_APPEND, req).created

    def read(self, session_id: str) -> list[tuple[str, bytes]]:
        return [(e.kind, e.body) for e in self.store(ops.LOG_READ, st.LogRead(session_id=session_id)).events]

    def sessions(self) -> list[str]:
        return [s.session_id for s in self.store(ops.LOG_SESSIONS, st.LogSessions()).sessions]


class StoreSpecs:
    """The spec-source port on spec_store."""

    def __init__(self, store: BusClient) -> None:
        self.store = store

    def version(self, spec_id: str, version: int | None = None) -> st.SpecVersionMsg:
        return self.store(ops.SPEC_GET, st.SpecGet(spec_id=spec_id, version=version))

    def revise(
        self, spec_id: str, base_version: int, weights: Sequence[float], *, author: str, message: str
    ) -> st.SpecVersionMsg:
        base = self.version(spec_id, base_version)
        req = st.SpecUpdate(
            spec_id=spec_id,
            base_version=base_version,
            geojson=base.geojson,
            author=author,
            message=message,
            weights=list(weights),
            lattice=base.lattice,
        )
        return self.store(ops.SPEC_UPDATE, req)

    def write(
        self,
        spec_id: str,
        base_version: int,
        geojson: dict[str, Any],
        *,
        weights: Sequence[float] | None,
        lattice: LatticeSettings | None,
        author: str,
        message: str,
    ) -> st.SpecVersionMsg:
        req = st.SpecUpdate(
            spec_id=spec_id,
            base_version=base_version,
            geojson=geojson,
            author=author,
            message=message,
            weights=None if weights is None else list(weights),
            lattice=lattice,
        )
        return self.store(ops.SPEC_UPDATE, req)

    def assignments(self) -> list[st.AssignmentMsg]:
        try:
            return self.store(ops.FLEET_GET, st.FleetGet(name=defaults.FLEET_DOC)).doc.assignments
        except NotFound:
            return []


class PoolPlanners:
    """One pool planner per spec version and feature set (each remembers its version's constraints)."""

    def __init__(self, pool: WorkerPool, keep: int = 256) -> None:
        self.pool, self.keep = pool, keep
        self._planners: OrderedDict[tuple[str, int, float | None], PoolPlanner] = OrderedDict()
        self._guard = threading.Lock()

    def planner(self, spec_id: str, spec_version: int, *, cells_m: float | None = None) -> PoolPlanner:
        key = (spec_id, spec_version, cells_m)
        with self._guard:
            p = self._planners.get(key)
            if p is None:
                p = self._planners[key] = self.pool.planner(spec_id, spec_version, cells_m=cells_m)
                while len(self._planners) > self.keep:
                    self._planners.popitem(last=False)
            self._planners.move_to_end(key)
            return p


class BusNotifier:
    def __init__(self, session: zenoh.Session, site: str) -> None:
        self.session, self.site = session, site

    def session_changed(self, notice: SessionNotice) -> None:
        self.session.put(keys.learner_event(self.site, "session", notice.session_id), encode(notice))


class LearnerService:
    """The learner's bus handlers around one :class:`SessionService`."""

    def __init__(
        self,
        session: zenoh.Session,
        site: str,
        pool: WorkerPool,
        *,
        timeout_s: float,
        registry_: CollectorRegistry | None = None,
    ) -> None:
        self.session, self.site = session, site
        self.store = BusClient(session, site, timeout_s)
        self.robots = RobotPublisher(session, site, registry_)
        self.planners = PoolPlanners(pool)
        self.sessions = SessionService(
            events=StoreEvents(self.store),
            specs=StoreSpecs(self.store),
            planners=self.planners,
            robots=self.robots,
            notify=BusNotifier(session, site),
            new_id=lambda: uuid.uuid4().hex[:12],
        )
        self._open = self._answers = None
        if registry_ is not None:
            self._open = Gauge("prefleet_learner_sessions_open", "Open learning sessions", registry=registry_)
            self._answers = Counter("prefleet_learner_answers", "Answers received", registry=registry_)

    def handlers(self) -> dict[ops.Op[Any, Any], Callable[[Any], Contract]]:
        return {
            ops.SESSION_CREATE: self.create,
            ops.SESSION_STATUS: lambda r: self.sessions.status(r.session_id, detail=r.detail),
            ops.SESSION_ANSWER: self.answer,
            ops.SESSION_CORRECT: self.correct,
            ops.SESSION_CORRECTION_PREVIEW: lambda r: self.sessions.feedback.preview(
                r.session_id, r.iteration, r.correction
            ),
            ops.SESSION_MODIFY: lambda r: self.sessions.feedback.modify(r.session_id, r.spec_version, r.author),
            ops.SESSION_PROPOSAL: lambda r: self.sessions.feedback.decide(
                r.session_id, r.proposal_id, r.decision, r.author, r.rule
            ),
            ops.SESSION_ACCEPT: lambda r: ln.SessionAcceptReply(
                version=self.sessions.accept(r.session_id, r.author, r.iteration)
            ),
            ops.SESSION_REPORT: lambda r: self.sessions.report(r.session_id),
            ops.SESSION_REVISION: lambda r: self.sessions.revision(r.session_id),
            ops.SESSION_PREVIEW: lambda r: self.sessions.preview(r.session_id),
            ops.SESSION_LIST: lambda r: ln.SessionListReply(sessions=self.sessions.sessions()),
            ops.STRATEGIES: lambda r: ln.StrategyListReply(strategies=list(registry.STRATEGIES)),
            ops.ROBOTS_REFRESH: lambda r: ln.RobotsRefreshReply(robots=self.replan(r.spec_id)),
            ops.ROBOTS_PATHS: lambda r: ln.RobotPathsReply(robots=self.robots.paths()),
        }

    def _count_open(self) -> None:
        if self._open is not None:
            self._open.set(self.sessions.open_sessions)

    def create(self, req: ln.SessionCreate) -> ln.SessionView:
        view = self.sessions.create(req)
        self._count_open()
        return view

    def answer(self, req: ln.SessionAnswer) -> ln.SessionView:
        view = self.sessions.answer(req.session_id, req.iteration, req.choice)
        if self._answers is not None:
            self._answers.inc()
        self._count_open()
        return view

    def correct(self, req: ln.SessionCorrect) -> ln.SessionView:
        view = self.sessions.feedback.correct(req.session_id, req.iteration, req.correction)
        if self._answers is not None:
            self._answers.inc()
        self._count_open()
        return view

    def recover(self) -> int:
        n = self.sessions.replay()
        self._count_open()
        log.info("recovered %d learning session(s); %d quarantined", n, len(self.sessions.quarantined))
        return n

    # -- robots ----------------------------------------------------------------------------
    def on_spec_version(self, sample: zenoh.Sample) -> None:
        """Zenoh callback: hand the announcement to a thread (never block here)."""
        threading.Thread(target=self._replan_announced, args=(sample.payload.to_bytes(),), daemon=True).start()

    def _replan_announced(self, payload: bytes) -> None:
        try:
            note = decode(payload, SpecAnnouncement)
            self.replan(note.spec_id, note.version)
        except Exception:
            log.exception("re-planning robots after a spec announcement failed")

    def replan(self, spec_id: str, version: int | None = None) -> int:
        """Plan every robot assigned to ``spec_id`` on its latest (or given) version; publish changes."""
        try:
            doc = self.store(ops.FLEET_GET, st.FleetGet(name=defaults.FLEET_DOC)).doc
        except NotFound:
            return 0
        if not any(a.spec_id == spec_id for a in doc.assignments):
            return 0
        v = self.store(ops.SPEC_GET, st.SpecGet(spec_id=spec_id, version=version))
        return replan_assignments(doc, v, self.planners.planner(spec_id, v.version), self.robots)
