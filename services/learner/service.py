"""The learner on the bus: the session application of :mod:`shared.sessions` wired to real adapters.

Adapters: spec_store's event logs and spec versions (typed calls), the planner pool (one
:class:`~services.planner.dispatcher.PoolPlanner` per spec version), robot paths and change
notices (Zenoh publications, the last path of every robot kept in spec_store). Robots assigned
in the fleet document are re-planned when a new version of their specification is announced,
except those a learning session holds (they drive its paths until it releases them; the replies
name them with the session). On start the learner sends the releases a learner stopped between a
session's end and its release left unsent (:meth:`LearnerService.resume`).

Writes name their caller (the bus user the router authenticated, :mod:`shared.keys`). Only the
gateway and the administrator may move robots: assign them, re-plan them, name them in a
session or close a session that names them. Every change to a session also names the role of
the person behind it (the gateway's caller), which the learner checks again (:func:`shared.roles.require`)
after the gateway did. The core's ports are adapted in :mod:`services.learner.ports`.
"""

from __future__ import annotations

import logging
import threading
import uuid
from collections.abc import Callable
from typing import Any

import zenoh
from prometheus_client import CollectorRegistry, Counter, Gauge

from services.bus.rpc import BusClient, arrival_order, author_of
from services.learner.ports import BusNotifier, PoolPlanners, StoreEvents, StoreSpecs
from services.learner.replans import Replans
from services.learner.robots import RobotPublisher
from services.planner.dispatcher import WorkerPool
from shared.contracts import events as ev
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import Contract, decode
from shared.contracts.events import SpecAnnouncement
from shared.errors import Forbidden, InvalidInput, NotFound, Unavailable
from shared.learning import defaults, registry
from shared.roles import require
from shared.sessions.fleet import Sent, plan_assignments
from shared.sessions.lifecycle import check_assignments
from shared.sessions.service import SessionService

log = logging.getLogger(__name__)
ROBOT_MOVERS = ("gateway", "admin")  # bus users that may move robots


def may_move_robots(caller: str) -> None:
    if caller not in ROBOT_MOVERS:
        raise Forbidden(caller, "move robots", ROBOT_MOVERS)


class LearnerService:
    """The learner's bus handlers around one :class:`SessionService`."""

    def __init__(
        self,
        session: zenoh.Session,
        site: str,
        pool: WorkerPool,
        *,
        timeout_s: float,
        user: str = "learner",
        registry_: CollectorRegistry | None = None,
        crash_after: str | None = None,
    ) -> None:
        self.session, self.site = session, site
        self.store = BusClient(session, site, timeout_s, user=user)
        self.robots = RobotPublisher(
            session, site, registry_, lambda paths: self.store(ops.ROBOT_PATHS_PUT, st.RobotPathsPut(paths=paths))
        )
        self.planners = PoolPlanners(pool)
        self.sessions = SessionService(
            events=StoreEvents(self.store, crash_after),
            specs=StoreSpecs(self.store),
            planners=self.planners,
            robots=self.robots,
            notify=BusNotifier(session, site),
            new_id=lambda: uuid.uuid4().hex[:12],
        )
        self.robots.holder = lambda robot_id: self._held().get(robot_id)
        self.order = self.sessions.order  # one send of a spec's fleet paths at a time (a re-plan, a release...)
        self.stop = threading.Event()  # set when the learner stops: re-plans waiting for a planner give up
        self.replans = Replans(self.order, self.stop, registry_)
        self._open = self._answers = None
        if registry_ is not None:
            self._open = Gauge("prefleet_learner_sessions_open", "Open learning sessions", registry=registry_)
            self._answers = Counter("prefleet_learner_answers", "Answers received", registry=registry_)

    def handlers(self) -> dict[ops.Op[Any, Any], Callable[..., Contract]]:
        """Every learner operation; a write's handler also gets its caller, robots/current its robot."""
        return {
            ops.SESSION_CREATE: self.create,
            ops.SESSION_STATUS: lambda r: self.sessions.status(r.session_id, detail=r.detail),
            ops.SESSION_ANSWER: self.answer,
            ops.SESSION_CORRECT: self.correct,
            ops.SESSION_CORRECTION_PREVIEW: lambda r: self.sessions.feedback.preview(
                r.session_id, r.iteration, r.correction
            ),
            ops.SESSION_MODIFY: self.modify,
            ops.SESSION_PROPOSAL: self.decide,
            ops.SESSION_ACCEPT: self.accept,
            ops.SESSION_CLOSE: self.close,
            ops.SESSION_REPORT: lambda r: self.sessions.report(r.session_id),
            ops.SESSION_REVISION: lambda r: self.sessions.revision(r.session_id),
            ops.SESSION_PREVIEW: lambda r: self.sessions.preview(r.session_id),
            ops.SESSION_LIST: lambda r: ln.SessionListReply(sessions=self.sessions.sessions(r.after, r.limit)),
            ops.STRATEGIES: lambda r: ln.StrategyListReply(strategies=list(registry.STRATEGIES)),
            ops.ROBOTS_REFRESH: self.refresh,
            ops.ROBOTS_PATHS: lambda r: ln.RobotPathsReply(robots=self.robots.paths(self._held())),
            ops.ROBOTS_ASSIGN: self.assign,
            ops.ROBOT_CURRENT: lambda r, robot: self.current(robot),
        }

    def _count_open(self) -> None:
        if self._open is not None:
            self._open.set(self.sessions.open_sessions)

    def create(self, req: ln.SessionCreate, caller: str) -> ln.SessionView:
        require(req.role, "session.create")
        if any(req.robots.values()):
            may_move_robots(caller)
            require(req.role, "fleet.assign")
        # A creation plans about six times as many paths as an answer, in several rounds: its plans
        # queue at the workers in arrival order, so a burst of creations does not go ahead of the
        # later rounds of the answers being served (theirs carry the answer's arrival).
        with arrival_order():
            view = self.sessions.create(req)
        self._count_open()
        self.robots.flush()  # the robots' new paths are stored before the reply
        return view

    def accept(self, req: ln.SessionAccept, caller: str) -> ln.SessionAcceptReply:
        require(req.role, "session.accept")
        version = self.sessions.accept(req.session_id, author_of(req.author, caller), req.iteration)
        self.robots.flush()  # the robots' new paths are stored before the reply
        return ln.SessionAcceptReply(version=version)

    def close(self, req: ln.SessionClose, caller: str) -> ln.SessionView:
        """Close a session unaccepted (the core checks the closer's role); it moves the robots it names."""
        if self.sessions.names_robots(req.session_id):
            may_move_robots(caller)
        view = self.sessions.close(req.session_id, author_of(req.author, caller), req.role, req.reason)
        self._count_open()
        self.robots.flush()  # the released robots' paths are stored before the reply
        return view

    def refresh(self, req: ln.RobotsRefresh, caller: str) -> ln.RobotsRefreshReply:
        may_move_robots(caller)
        sent = self.replan(req.spec_id)
        self.robots.flush()
        return ln.RobotsRefreshReply(robots=sent.planned, sent=sent.paths, stopped=sent.stops, held=sent.held)

    def assign(self, req: ln.RobotsAssign, caller: str) -> ln.RobotsRefreshReply:
        """Plan every assignment (refusing the document if one cannot be planned), store the
        document, then send every robot its path: a refused document changes nothing."""
        may_move_robots(caller)
        robots = [a.robot_id for a in req.doc.assignments]
        if len(set(robots)) != len(robots):
            raise InvalidInput(
                "assignments", "each robot assigned once", sorted({r for r in robots if robots.count(r) > 1})
            )
        check_assignments(req.doc.assignments, self.sessions.lifecycle.held())  # a session's robot on its task only
        specs = [a.spec_id for a in req.doc.assignments]
        with self.order.specs([*specs, *(a.spec_id for a in self._fleet().assignments)]):  # no re-plan crosses it
            return self._assign(req.doc)

    def _assign(self, doc: st.FleetDoc) -> ln.RobotsRefreshReply:
        """:meth:`assign` under the locks of the specs of the document and the one before it."""
        robots = [a.robot_id for a in doc.assignments]
        planned = []
        for spec_id in dict.fromkeys(a.spec_id for a in doc.assignments):
            v = self.store(ops.SPEC_GET, st.SpecGet(spec_id=spec_id))
            planned.append((v, plan_assignments(doc, v, self.planners)))
        before = self._fleet().assignments
        self.store(ops.FLEET_PUT, st.FleetPut(name=defaults.FLEET_DOC, doc=doc))
        sent, stopped, held_now = [], [], {}
        styles = {a.robot_id: a.style for a in doc.assignments}
        with self.sessions.lifecycle.sending() as held:  # a robot a session holds drives its paths on
            for v, results in planned:
                for robot_id, result in results:
                    if robot_id in held:
                        held_now[robot_id] = held[robot_id]
                        continue
                    why = f"assigned: spec {v.spec_id} v{v.version}"
                    if self.robots.publish(robot_id, v.spec_id, v.version, result, why, style=styles[robot_id]):
                        sent.append(robot_id)
            for a in before:  # a robot taken off the document stops instead of driving its old task on
                last = self.robots.current(a.robot_id)
                if a.robot_id not in robots and a.robot_id not in held and last is not None:
                    stop = "unassigned: no task in the fleet"
                    if self.robots.withdraw(a.robot_id, last.spec_id, last.spec_version, stop):
                        stopped.append(a.robot_id)
        for v, _ in planned:
            self.order.sent(v.spec_id, v.version)
        self.robots.flush()  # sent at once, stored in one batch before the reply
        return ln.RobotsRefreshReply(robots=sum(len(r) for _, r in planned), sent=sent, stopped=stopped, held=held_now)

    def current(self, robot_id: str) -> ev.RobotCurrentReply:
        return ev.RobotCurrentReply(path=self.robots.current(robot_id))

    def modify(self, req: ln.SessionModify, caller: str) -> ln.SessionView:
        require(req.role, "session.modify")
        return self.sessions.feedback.modify(req.session_id, req.spec_version, author_of(req.author, caller))

    def decide(self, req: ln.ProposalDecide, caller: str) -> ln.SessionView:
        """Accept, edit or reject a proposed rule: accepting or editing writes a spec version."""
        require(req.role, "session.accept")
        author = author_of(req.author, caller)
        return self.sessions.feedback.decide(req.session_id, req.proposal_id, req.decision, author, req.rule)

    def answer(self, req: ln.SessionAnswer, caller: str) -> ln.SessionView:
        require(req.role, "session.answer")
        view = self.sessions.answer(req.session_id, req.iteration, req.choice)
        if self._answers is not None:
            self._answers.inc()
        self._count_open()
        self.robots.flush()
        return view

    def correct(self, req: ln.SessionCorrect, caller: str) -> ln.SessionView:
        require(req.role, "session.answer")
        view = self.sessions.feedback.correct(req.session_id, req.iteration, req.correction)
        if self._answers is not None:
            self._answers.inc()
        self._count_open()
        self.robots.flush()
        return view

    def recover(self) -> int:
        """Take back the robots' last paths and every session from spec_store."""
        self.robots.load(self.store(ops.ROBOT_PATHS_GET, st.RobotPathsGet()).paths)
        n = self.sessions.replay()
        self._count_open()
        log.info("recovered %d learning session(s); %d quarantined", n, len(self.sessions.quarantined))
        return n

    def resume(self, stop: threading.Event, retry_s: float = 2.0) -> int:
        """After :meth:`recover`: send every release a stopped learner left unsent, retrying while
        the planners or the store do not answer (until ``stop`` is set); returns how many were sent."""
        sent = 0
        while True:
            try:
                sent += self.sessions.lifecycle.resume()
                break
            except Unavailable as exc:
                log.warning("sessions' releases wait for %s; trying again in %g s", exc.message, retry_s)
                if stop.wait(retry_s):
                    break
        if sent:
            log.info("sent the release of %d ended session(s) that a stopped learner left unsent", sent)
        return sent

    def _held(self) -> dict[str, str]:
        """Every robot a session holds now, with the session."""
        return {robot: h.session_id for robot, h in self.sessions.lifecycle.held().items()}

    # -- robots ----------------------------------------------------------------------------
    def on_spec_version(self, sample: zenoh.Sample) -> None:
        """Zenoh callback: hand the announcement to a thread (never block here); a garbled one is logged."""
        try:
            note = decode(sample.payload.to_bytes(), SpecAnnouncement)
        except Exception as exc:
            log.warning("ignored a spec announcement: %s", exc)
            return
        self.replans.announced(note.spec_id, note.version)

    def replan(self, spec_id: str, version: int | None = None) -> Sent:
        """Plan every robot assigned to ``spec_id`` on its latest (or given) version and publish the
        changes (:meth:`~shared.sessions.order.FleetOrder.replan`: one re-plan of a spec at a time,
        none on a version older than one its robots were sent, none to a robot a session holds)."""
        return self.order.replan(spec_id, version)

    def _fleet(self) -> st.FleetDoc:
        """The stored fleet document (empty before the first assignment)."""
        try:
            return self.store(ops.FLEET_GET, st.FleetGet(name=defaults.FLEET_DOC)).doc
        except NotFound:
            return st.FleetDoc()
