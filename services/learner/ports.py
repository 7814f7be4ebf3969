"""The learner's adapters of the session core's ports: spec_store's event logs, spec versions and
fleet document (typed bus calls), the planner pool (one planner per spec version) and the
change notices it publishes."""

from __future__ import annotations

import logging
import os
import signal
import threading
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import zenoh

from services.bus.rpc import BusClient
from services.planner.dispatcher import PoolPlanner, WorkerPool
from shared import keys
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import encode
from shared.contracts.common import LatticeSettings
from shared.contracts.events import SessionNotice
from shared.contracts.planner import StyleRef
from shared.errors import NotFound
from shared.learning import defaults

log = logging.getLogger(__name__)
CRASH_AFTER = "PREFLEET_CRASH_AFTER_EVENT"
"""For crash-recovery tests only: a learner started with this variable set to an event kind
(``close``, ``accepted``...) kills itself with SIGKILL right after it has logged such an event, so
that a test can stop it at that very point of an operation."""


class StoreEvents:
    """The event-log port on spec_store (``crash_after``: :data:`CRASH_AFTER`)."""

    def __init__(self, store: BusClient, crash_after: str | None = None) -> None:
        self.store, self.crash_after = store, crash_after

    def append(self, session_id: str, idem_key: str, kind: str, body: bytes) -> bool:
        req = st.LogAppend(session_id=session_id, idem_key=idem_key, kind=kind, body=body)
        created = self.store(ops.LOG_APPEND, req).created
        if kind == self.crash_after:
            log.warning("%s=%s: killing the learner after logging it for session %s", CRASH_AFTER, kind, session_id)
            os.kill(os.getpid(), signal.SIGKILL)
        return created

    def read(self, session_id: str) -> list[tuple[str, bytes]]:
        return [(e.kind, e.body) for e in self.store(ops.LOG_READ, st.LogRead(session_id=session_id)).events]

    def sessions(self) -> list[tuple[str, bytes | None]]:
        return [(s.session_id, s.settled) for s in self.store(ops.LOG_SESSIONS, st.LogSessions()).sessions]


class StoreSpecs:
    """The spec-source port on spec_store."""

    def __init__(self, store: BusClient) -> None:
        self.store = store

    def version(self, spec_id: str, version: int | None = None) -> st.SpecVersionMsg:
        return self.store(ops.SPEC_GET, st.SpecGet(spec_id=spec_id, version=version))

    def revise(
        self, spec_id: str, base_version: int, weights: Sequence[float | None], *, author: str, message: str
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
        self._planners: OrderedDict[tuple[str, int, StyleRef | None, float | None], PoolPlanner] = OrderedDict()
        self._guard = threading.Lock()

    def planner(
        self, spec_id: str, spec_version: int, style: StyleRef | None = None, *, cells_m: float | None = None
    ) -> PoolPlanner:
        key = (spec_id, spec_version, style, cells_m)
        with self._guard:
            p = self._planners.get(key)
            if p is None:
                p = self._planners[key] = self.pool.planner(spec_id, spec_version, style, cells_m=cells_m)
                while len(self._planners) > self.keep:
                    self._planners.popitem(last=False)
            self._planners.move_to_end(key)
            return p


class BusNotifier:
    def __init__(self, session: zenoh.Session, site: str) -> None:
        self.session, self.site = session, site

    def session_changed(self, notice: SessionNotice) -> None:
        self.session.put(keys.learner_event(self.site, "session", notice.session_id), encode(notice, reuse=("view",)))
