"""In-memory ports of the session application: the fleet without a bus, for tests, simulated
sessions and benchmarks (the services use the real ones in services/learner)."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from shared.contracts.common import LatticeSettings
from shared.contracts.events import SessionNotice
from shared.contracts.log import SETTLED
from shared.contracts.planner import StyleRef
from shared.contracts.store import AssignmentMsg, SpecVersionMsg
from shared.errors import Conflict, InvalidInput, NotFound
from shared.lattice.config import LatticeConfig
from shared.planning.task import PlanResult
from shared.rules.diff import carried_weights
from shared.rules.geojson import spec_from_geojson
from shared.sessions.lifecycle import utc_now
from shared.sessions.local import LocalPlanner
from shared.sessions.service import SessionService


@dataclass
class MemoryLog:
    """Append-only logs with idempotency keys: the same key and body is stored once, another body is a conflict."""

    logs: dict[str, list[tuple[str, str, bytes]]] = field(default_factory=dict)

    def append(self, session_id: str, idem_key: str, kind: str, body: bytes) -> bool:
        log = self.logs.setdefault(session_id, [])
        for key, k, b in log:
            if key == idem_key:
                if (k, b) != (kind, body):
                    raise Conflict(f"idempotency key {idem_key!r} was used for another event")
                return False
        log.append((idem_key, kind, body))
        return True

    def read(self, session_id: str) -> list[tuple[str, bytes]]:
        return [(k, b) for _, k, b in self.logs.get(session_id, [])]

    def sessions(self) -> list[tuple[str, bytes | None]]:
        ends = {sid: log[-1] for sid, log in self.logs.items() if log}
        return [(sid, b if k == SETTLED else None) for sid, (_, k, b) in sorted(ends.items())]


def linear_version(versions: dict[str, list[SpecVersionMsg]], spec_id: str, version: int | None) -> SpecVersionMsg:
    """Version ``version`` (1-based; None: the latest) of a spec whose versions form one line."""
    if spec_id not in versions:
        raise NotFound("spec", spec_id)
    vs = versions[spec_id]
    if version is None:
        return vs[-1]
    if not 1 <= version <= len(vs):
        raise NotFound("spec version", f"{spec_id}@{version}")
    return vs[version - 1]


@dataclass
class MemorySpecs:
    """Linear spec versions (no rules stored: the planners hold them) and a fleet document."""

    versions: dict[str, list[SpecVersionMsg]] = field(default_factory=dict)
    fleet: list[AssignmentMsg] = field(default_factory=list)
    lattice: LatticeSettings = field(default_factory=lambda: LatticeSettings.of(LatticeConfig()))

    def assignments(self) -> list[AssignmentMsg]:
        return list(self.fleet)

    def add(self, spec_id: str) -> None:
        self.versions[spec_id] = [self._version(spec_id, 1, None)]

    def _version(
        self, spec_id: str, n: int, weights: Sequence[float | None] | None, author: str = "t", message: str = "m"
    ) -> SpecVersionMsg:
        geo: dict[str, Any] = {"type": "FeatureCollection", "features": []}
        return SpecVersionMsg(
            spec_id=spec_id,
            version=n,
            parent=n - 1 or None,
            map_hash="0" * 64,
            author=author,
            message=message,
            created_at="t",
            geojson=geo,
            weights=None if weights is None else list(weights),
            lattice=self.lattice,
        )

    def version(self, spec_id: str, version: int | None = None) -> SpecVersionMsg:
        return linear_version(self.versions, spec_id, version)

    def revise(
        self, spec_id: str, base_version: int, weights: Sequence[float | None], *, author: str, message: str
    ) -> SpecVersionMsg:
        vs = self.versions[spec_id]
        if base_version != len(vs):
            raise Conflict(
                f"spec {spec_id}: base_version {base_version} is not the latest version {len(vs)}", "base_version"
            )
        vs.append(self._version(spec_id, len(vs) + 1, list(weights), author, message))
        return vs[-1]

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
    ) -> SpecVersionMsg:
        vs = self.versions[spec_id]
        if base_version != len(vs):
            raise Conflict(
                f"spec {spec_id}: base_version {base_version} is not the latest version {len(vs)}", "base_version"
            )
        kept = (
            carried_weights(spec_from_geojson(vs[-1].geojson), spec_from_geojson(geojson), vs[-1].weights)
            if weights is None
            else list(weights)
        )  # as spec_store: a version written without weights keeps those of its unchanged rules
        v = self._version(spec_id, len(vs) + 1, kept, author, message)
        vs.append(v.model_copy(update={"geojson": geojson, "lattice": lattice or v.lattice, "author": author}))
        return vs[-1]


@dataclass
class Recorder:
    """The robot sink and the notifier: what robots and clients were sent (``stops``: robots told to
    stop; ``by``: the session that sent each robot its last path, None for the fleet; ``styles``:
    the driving style each robot's last path was planned on)."""

    paths: list[tuple[str, int, PlanResult, str]] = field(default_factory=list)
    notices: list[SessionNotice] = field(default_factory=list)
    stops: list[tuple[str, int, str]] = field(default_factory=list)
    by: dict[str, str | None] = field(default_factory=dict)
    on: dict[str, tuple[str, int]] = field(default_factory=dict)  # the spec version of each robot's last message
    styles: dict[str, StyleRef | None] = field(default_factory=dict)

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
        self.paths.append((robot_id, version, result, reason))
        self.by[robot_id], self.on[robot_id] = session, (spec_id, version)
        self.styles[robot_id] = style
        return True

    def withdraw(self, robot_id: str, spec_id: str, version: int, reason: str) -> bool:
        self.stops.append((robot_id, version, reason))
        self.by[robot_id], self.on[robot_id] = None, (spec_id, version)
        return True

    def sent_by(self, robot_id: str) -> str | None:
        return self.by.get(robot_id)

    def driven(self, robot_id: str) -> tuple[str, int] | None:
        return self.on.get(robot_id)

    def flush(self) -> bool:
        return True

    def session_changed(self, notice: SessionNotice) -> None:
        self.notices.append(notice)


@dataclass
class World:
    """All ports in memory, one in-process planner per spec id (every version of it)."""

    log: MemoryLog = field(default_factory=MemoryLog)
    specs: MemorySpecs = field(default_factory=MemorySpecs)
    out: Recorder = field(default_factory=Recorder)
    planners: dict[str, LocalPlanner] = field(default_factory=dict)
    ids: itertools.count[int] = field(default_factory=itertools.count)
    now: Callable[[], str] = utc_now  # the sessions' clock (when one is closed)

    def add(self, spec_id: str, planner: LocalPlanner) -> None:
        self.specs.add(spec_id)
        self.planners[spec_id] = planner

    def planner(
        self, spec_id: str, spec_version: int, style: StyleRef | None = None, *, cells_m: float | None = None
    ) -> LocalPlanner:
        if style is not None:
            raise NotFound("robot type style", f"{style.robot_type}@{style.version}")
        if cells_m is not None:
            raise InvalidInput("cells_m", "a world whose planners plan on the rules only (no cost map here)", cells_m)
        return self.planners[spec_id]

    def service(self) -> SessionService:
        return SessionService(
            events=self.log,
            specs=self.specs,
            planners=self,
            robots=self.out,
            notify=self.out,
            new_id=lambda: f"gen-{next(self.ids)}",
            now=self.now,
        )
