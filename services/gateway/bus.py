"""The gateway's side of the bus: one session, typed calls, the planner pool, server push."""

from __future__ import annotations

import logging
import threading

import zenoh

from services.bus.config import BusConfig
from services.bus.rpc import LEARNER_TIMEOUT_S, BusClient
from services.bus.watch import RouterWatch
from services.gateway.events import EventHub
from services.gateway.robot_status import PUSH_S, RobotStatuses
from services.planner.dispatcher import PoolPlanner, WorkerPool
from services.runtime import open_session
from shared import keys
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts import store as st
from shared.contracts.base import Contract, decode
from shared.contracts.events import RobotNotice, SessionNotice, SpecAnnouncement
from shared.contracts.ops import Op, Rep, Req
from shared.errors import InvalidInput

log = logging.getLogger(__name__)
NOTICES: dict[str, type[Contract]] = {"session": SessionNotice, "robot": RobotNotice}
READY_SERVICES = ("spec_store", "planner", "learner")  # what the gateway needs to answer


class GatewayBus:
    def __init__(self, cfg: BusConfig) -> None:
        self.cfg = cfg
        self.session = open_session(cfg)  # no router: one error naming --connect
        self.watch = RouterWatch(self.session, cfg.connect)  # its loss and return are logged
        self.call = BusClient(self.session, cfg.site, cfg.timeout_s, user=cfg.user)
        self.pool = WorkerPool(self.session, cfg.site)  # each chunk within dispatcher.CHUNK_TIMEOUT_S
        self.hub = EventHub()
        self.statuses = RobotStatuses()
        self._stopping = threading.Event()
        threading.Thread(target=self._push_statuses, daemon=True, name="robot-status-push").start()
        self._alive_lock = threading.Lock()
        self._alive: set[str] = set()  # liveliness tokens seen and not yet dropped
        self._alive_sub = self.session.liveliness().declare_subscriber(
            keys.alive_any(cfg.site), self._on_token, history=True
        )
        self._subs = [
            self.session.declare_subscriber(keys.learner_events_all(cfg.site), self._on_learner_event),
            self.session.declare_subscriber(keys.spec_versions_all(cfg.site), self._on_spec_version),
            self.session.declare_subscriber(keys.robot_statuses_all(cfg.site), self._on_robot_status),
        ]

    def _on_token(self, sample: zenoh.Sample) -> None:
        """Track the liveliness tokens; when a service comes or goes (the learner restarting, the
        last planner worker gone), tell the open event streams (a ``service`` event)."""
        key = str(sample.key_expr)
        try:
            keys.alive_service(key)
        except InvalidInput:  # not a service's token (the router's rules let none through): ignored
            return
        with self._alive_lock:
            before = self._ready_locked()
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(key)
            else:
                self._alive.discard(key)
            after = self._ready_locked()
        if after != before:
            self.hub.publish("service", {"services": after})

    def _on_learner_event(self, sample: zenoh.Sample) -> None:
        if not len(self.hub):  # nobody listens: skip decoding (a session notice holds the whole view)
            return
        kind = keys.last_segment(str(sample.key_expr), 2)
        try:
            notice = decode(sample.payload.to_bytes(), NOTICES[kind])
        except Exception as exc:  # a garbled notice is dropped, never fatal
            log.warning("ignored an event on %s: %s", sample.key_expr, exc)
            return
        self.hub.publish(kind, notice.model_dump(mode="json"))

    def _on_spec_version(self, sample: zenoh.Sample) -> None:
        if not len(self.hub):
            return
        try:
            note = decode(sample.payload.to_bytes(), SpecAnnouncement)
        except Exception as exc:
            log.warning("ignored a spec announcement on %s: %s", sample.key_expr, exc)
            return
        self.hub.publish("spec", note.model_dump(mode="json"))

    def _on_robot_status(self, sample: zenoh.Sample) -> None:
        """Keep a robot's report (pushed with the others heard meanwhile: :meth:`_push_statuses`)."""
        self.statuses.receive(str(sample.key_expr), sample.payload.to_bytes())

    def _push_statuses(self) -> None:
        """Every :data:`PUSH_S` s, the reports heard meanwhile as one ``robot-status`` event."""
        while not self._stopping.wait(PUSH_S):
            robots = self.statuses.fresh()
            if robots and len(self.hub):
                self.hub.publish("robot-status", {"robots": robots})

    def close(self) -> None:
        self._stopping.set()
        for sub in reversed(self._subs):
            sub.undeclare()  # type: ignore[no-untyped-call]
        self._alive_sub.undeclare()  # type: ignore[no-untyped-call]
        self.pool.close()
        self.watch.close()
        self.session.close()  # type: ignore[no-untyped-call]

    def learner(self, op: Op[Req, Rep], request: Req) -> Rep:
        """A learner operation; learning may plan on many workers, so it may take longer."""
        return self.call(op, request, timeout=LEARNER_TIMEOUT_S)

    async def alearner(self, op: Op[Req, Rep], request: Req) -> Rep:
        """:meth:`learner` for an ``async`` route: no thread of the pool waits for the reply."""
        return await self.call.acall(op, request, timeout=LEARNER_TIMEOUT_S)

    def version(self, spec_id: str, version: int | None = None) -> st.SpecVersionMsg:
        return self.call(ops.SPEC_GET, st.SpecGet(spec_id=spec_id, version=version))

    def planner(self, spec_id: str, version: int, style: pl.StyleRef | None = None) -> PoolPlanner:
        """Planners of a spec version, on its own lattice or on a robot type's style lattice."""
        return self.pool.planner(spec_id, version, style)

    def ready(self) -> dict[str, bool]:
        """Which services hold a liveliness token right now.

        The tokens come from a liveliness subscriber (with history), so the answer is local and
        immediate: a busy router or a loaded machine cannot make a live fleet look unready.
        """
        with self._alive_lock:
            return self._ready_locked()

    def _ready_locked(self) -> dict[str, bool]:
        services = {keys.alive_service(k) for k in self._alive}
        return {s: s in services for s in READY_SERVICES}
