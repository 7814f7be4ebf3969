"""The learner on the bus: learning sessions, event-sourced in spec_store, and robot paths.

Every query shown and every answer received is appended to the session's log in spec_store
before the request is acknowledged; on start the learner replays every open session's log.
Whenever a task's best path changes, each robot assigned to it receives the path on
``.../robots/<robot_id>/path``. Robots assigned in the fleet document are re-planned when a
new version of their specification is announced.
"""

from __future__ import annotations

import logging
import threading
import uuid
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh
from prometheus_client import CollectorRegistry, Counter, Gauge

from services.bus.rpc import Handler, request
from services.learner.robots import RobotPublisher
from services.learner.views import session_view
from services.planner.dispatcher import PoolPlanner, WorkerPool
from shared import keys
from shared.errors import InvalidInput, NotFound
from shared.learning import session as ls
from shared.learning.report import session_report
from shared.learning.strategies import Strategy, strategy, strategy_name
from shared.planning.dijkstra import InProcessPlanner
from shared.planning.task import PlanResult
from shared.rules.features import FeatureMatrix
from shared.wire import (
    decode,
    encode,
    read_float,
    read_int,
    read_list,
    read_map,
    read_str,
    read_text,
    task_from_wire,
)

log = logging.getLogger(__name__)
PlannerOf = Callable[[str, str, int], InProcessPlanner]
FLEET_DOC = "default"


class LearnerService:
    def __init__(
        self,
        session: zenoh.Session,
        site: str,
        pool: WorkerPool,
        planner_of: PlannerOf,
        *,
        timeout_s: float,
        registry: CollectorRegistry | None = None,
    ) -> None:
        self.session, self.site, self.pool, self.planner_of = session, site, pool, planner_of
        self.timeout_s = timeout_s
        self.sessions: dict[str, ls.SessionState] = {}
        self._strategies: dict[str, Strategy] = {}
        self._learned_cache: dict[str, tuple[int, dict[str, Any]]] = {}
        self._locks: dict[str, threading.RLock] = {}
        self._guard = threading.Lock()
        self.robots = RobotPublisher(session, site, registry)
        self._reports: dict[str, tuple[int, dict[str, Any]]] = {}
        self._open = (
            Gauge("prefleet_learner_sessions_open", "Open learning sessions", registry=registry) if registry else None
        )
        self._answers = Counter("prefleet_learner_answers", "Answers received", registry=registry) if registry else None

    def features_of(self, map_hash: str, spec_id: str, version: int) -> FeatureMatrix:
        return self.planner_of(map_hash, spec_id, version).features

    # -- plumbing ------------------------------------------------------------------------
    def handlers(self) -> dict[str, Handler]:
        ops = {
            "session/create": self.create,
            "session/query": self.query,
            "session/answer": self.answer,
            "session/status": self.status,
            "session/accept": self.accept,
            "session/report": self.report,
            "session/list": self.list_sessions,
            "robots/refresh": self.refresh,
            "robots/paths": self.robot_paths,
        }
        return {keys.learner(self.site, op): fn for op, fn in ops.items()}

    def _store(self, op: str, body: dict[str, Any]) -> dict[str, Any]:
        return request(self.session, keys.store(self.site, op), body, timeout=self.timeout_s)

    def _append(self, session_id: str, idem_key: str, kind: str, body: dict[str, Any]) -> bool:
        reply = self._store(
            "log/append", {"session_id": session_id, "idem_key": idem_key, "kind": kind, "body": encode(body)}
        )
        return bool(reply["created"])

    def _lock(self, session_id: str) -> threading.RLock:
        """One re-entrant lock per session: its strategy's LP solver is not safe across threads."""
        with self._guard:
            return self._locks.setdefault(session_id, threading.RLock())

    def _planner(self, cfg: ls.SessionConfig) -> PoolPlanner:
        return self.pool.planner(map_hash=cfg.map_hash, spec_id=cfg.spec_id, spec_version=cfg.spec_version, dim=cfg.dim)

    def _state(self, session_id: str) -> ls.SessionState:
        state = self.sessions.get(session_id)
        if state is None:
            raise NotFound("learning session", session_id)
        return state

    def _strategy(self, state: ls.SessionState) -> Strategy:
        sid = state.config.session_id
        if sid not in self._strategies:
            self._strategies[sid] = strategy(state.config.strategy, state.config.subset)
        return self._strategies[sid]

    def _learned(self, state: ls.SessionState) -> dict[str, Any]:
        """Estimate and strategy summary (LPs for the deterministic strategy), solved once per answer count."""
        sid = state.config.session_id
        with self._lock(sid):
            cached = self._learned_cache.get(sid)
            if cached is None or cached[0] != state.answers:
                strat = self._strategy(state)
                cached = (state.answers, {"estimate": strat.final_weights(state).tolist(), **strat.summary(state)})
                self._learned_cache[sid] = cached
            return cached[1]

    def _count_open(self) -> None:
        if self._open is not None:
            self._open.set(sum(1 for s in self.sessions.values() if not s.done))

    def recover(self) -> int:
        """Replay the log of every session not closed; returns how many were rebuilt."""
        listed = self._store("log/sessions", {})["sessions"]
        for item in listed:
            sid = item["session_id"]
            events = self._store("log/read", {"session_id": sid})["events"]
            self.sessions[sid] = ls.replay((e["kind"], decode(e["body"])) for e in events)
        self._count_open()
        log.info("recovered %d learning session(s)", len(listed))
        return len(listed)

    # -- robots ----------------------------------------------------------------------------
    def _publish(self, robot_id: str, spec_id: str, version: int, result: PlanResult, reason: str) -> None:
        record = self.robots.publish(robot_id, spec_id, version, result, reason)
        if record is not None:
            self._event("robot", record)

    def _event(self, kind: str, body: dict[str, Any]) -> None:
        """Tell whoever listens (the gateway's server push) that something changed."""
        topic = body.get("session_id", body.get("robot_id", "fleet"))
        self.session.put(keys.learner_event(self.site, kind, str(topic)), encode({"kind": kind, **body}))

    def _publish_tasks(self, state: ls.SessionState, indices: list[int], reason: str) -> None:
        cfg = state.config
        for i in indices:
            for robot in cfg.robots.get(cfg.tasks[i].task_id, ()):
                self._publish(robot, cfg.spec_id, cfg.spec_version, state.best[i].result, reason)

    def on_spec_version(self, sample: zenoh.Sample) -> None:
        """Zenoh callback: hand the announcement to a thread (never block here)."""
        threading.Thread(target=self._replan_fleet, args=(sample.payload.to_bytes(),), daemon=True).start()

    def _replan_fleet(self, payload: bytes) -> None:
        try:
            doc = decode(payload)
            self.replan_assignments(str(doc["spec_id"]), int(doc["version"]))
        except Exception:
            log.exception("re-planning robots after a spec announcement failed")

    def replan_assignments(self, spec_id: str, version: int | None = None) -> int:
        """Plan every robot assigned to ``spec_id`` on its latest (or given) version; publish changes."""
        try:
            fleet = self._store("fleet/get", {"name": FLEET_DOC})["doc"]
        except NotFound:
            return 0
        chosen = [a for a in fleet.get("assignments", []) if a.get("spec_id") == spec_id]
        if not chosen:
            return 0
        v = self._store("spec/get", {"spec_id": spec_id, **({"version": version} if version else {})})["version"]
        features = self.features_of(v["map_hash"], spec_id, v["version"])
        w = np.array(v["weights"]) if v["weights"] is not None else features.initial_weights()
        tasks = [task_from_wire(a["task"], f"assignments[{i}].task.") for i, a in enumerate(chosen)]
        planner = self.pool.planner(
            map_hash=v["map_hash"], spec_id=spec_id, spec_version=v["version"], dim=features.dim
        )
        [results] = planner.plan_batch(tasks, w[None, :])
        for a, r in zip(chosen, results, strict=True):
            self._publish(str(a["robot_id"]), spec_id, int(v["version"]), r, f"spec {spec_id} version {v['version']}")
        return len(chosen)

    def refresh(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        return encode({"robots": self.replan_assignments(read_text(doc, "spec_id", max_len=64))})

    # -- sessions ----------------------------------------------------------------------------
    def _view(self, state: ls.SessionState) -> dict[str, Any]:
        cfg = state.config
        return session_view(state, self.features_of(cfg.map_hash, cfg.spec_id, cfg.spec_version), self._learned(state))

    def _advance(self, state: ls.SessionState) -> ls.SessionState:
        """Pose the next query (logged first), or close the session when there is none."""
        sid = state.config.session_id
        if state.done:
            if state.closed is None:
                self._append(sid, "closed", "closed", {"reason": "budget spent"})
                state = ls.close(state, "budget spent")
            return state
        q = self._strategy(state).propose(state, self._planner(state.config))
        if q is None:
            self._append(sid, "closed", "closed", {"reason": "no new non-equivalent path"})
            return ls.close(state, "no new non-equivalent path")
        self._append(sid, f"query:{q.iteration}", "query", ls.query_event(q))
        return ls.pose_query(state, q)

    def create(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        sid = keys.check_id(
            "session_id", read_str(doc, "session_id", max_len=64, optional=True) or uuid.uuid4().hex[:12]
        )
        spec_id = read_text(doc, "spec_id", max_len=64)
        policy = read_str(doc, "policy", max_len=32, optional=True)
        strat = strategy_name(read_text(doc, "strategy", max_len=32), policy)  # refused before anything is written
        budget = read_int(doc, "budget", lo=1, hi=10_000)
        seed = read_int(doc, "seed", optional=True) or 0
        subset = read_int(doc, "subset", lo=1, hi=1000, optional=True) or 5
        p_hat = read_float(doc, "p_hat", optional=True) or 0.85
        if not 0.5 < p_hat <= 1.0:
            raise InvalidInput("p_hat", "an assumed accuracy in (0.5, 1]", p_hat)
        wanted = read_int(doc, "spec_version", lo=1, optional=True)
        tasks = tuple(task_from_wire(t, f"tasks[{i}].") for i, t in enumerate(read_list(doc, "tasks", max_len=1000)))
        if not tasks:
            raise InvalidInput("tasks", "at least one task")
        if len({t.task_id for t in tasks}) != len(tasks):
            raise InvalidInput("tasks", "distinct task ids")
        robots_doc = read_map(doc, "robots") if doc.get("robots") is not None else {}
        robots = {str(k): tuple(keys.check_id("robot_id", str(r)) for r in v) for k, v in robots_doc.items()}
        unknown = set(robots) - {t.task_id for t in tasks}
        if unknown:
            raise InvalidInput("robots", "task ids of this session", sorted(unknown))
        assert budget is not None
        with self._lock(sid):
            if sid in self.sessions:
                return encode(self._view(self.sessions[sid]))
            v = self._store("spec/get", {"spec_id": spec_id, **({"version": wanted} if wanted else {})})["version"]
            features = self.features_of(v["map_hash"], spec_id, v["version"])
            cfg = ls.SessionConfig(
                sid,
                spec_id,
                int(v["version"]),
                v["map_hash"],
                tasks,
                robots,
                strat,
                budget,
                seed,
                features.lower,
                features.upper,
                float(doc.get("eps", 1e-3)),
                subset,
                p_hat,
            )
            w0 = features.initial_weights()
            [p0] = self._planner(cfg).plan_batch(list(tasks), w0[None, :])
            initial = tuple(ls.Candidate(w0, r) for r in p0)
            self._append(sid, "created", "created", ls.created_event(cfg, initial))
            state = ls.start(cfg, initial)
            self._publish_tasks(state, list(range(len(tasks))), "session start: every rule obeyed")
            state = self._advance(state)
            self.sessions[sid] = state
            self._count_open()
            view = encode(self._view(state))
            self._session_event(state, "created")
            return view

    def query(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        return encode(self._view(self._state(read_text(doc, "session_id", max_len=64))))

    status = query

    def answer(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        sid = read_text(doc, "session_id", max_len=64)
        iteration = read_int(doc, "iteration", lo=1)
        choice = read_text(doc, "choice", max_len=8)
        assert iteration is not None
        if choice not in ls.CHOICES:
            raise InvalidInput("choice", "one of a, b, same", choice)
        with self._lock(sid):
            state = self._state(sid)
            if state.answers >= iteration:  # a retried answer that was applied already
                return encode(self._view(state))
            ls.answer(state, iteration, choice)  # validate before logging
            self._append(sid, f"answer:{iteration}", "answer", {"iteration": iteration, "choice": choice})
            task_index = state.pending.task_index if state.pending else 0
            state = ls.answer(state, iteration, choice)
            if self._answers is not None:
                self._answers.inc()
            if choice == "b":
                self._publish_tasks(state, [task_index], f"operator preferred a new path (query {iteration})")
            state = self._advance(state)
            self.sessions[sid] = state
            self._count_open()
            view = encode(self._view(state))
            self._session_event(state, "answered")
            return view

    def accept(self, payload: bytes | None) -> bytes:
        """Write the revised specification: the session's estimate as the version's weights."""
        doc = decode(payload)
        sid = read_text(doc, "session_id", max_len=64)
        state = self._state(sid)
        cfg = state.config
        v = self._store("spec/get", {"spec_id": cfg.spec_id, "version": cfg.spec_version})["version"]
        reply = self._store(
            "spec/update",
            {
                "spec_id": cfg.spec_id,
                "base_version": cfg.spec_version,  # a rule edited meanwhile makes this a conflict, not a loss
                "geojson": v["geojson"],
                "author": read_text(doc, "author", max_len=200),
                "weights": self._learned(state)["estimate"],
                "message": f"revised by learning session {sid} after {state.answers} answer(s)",
            },
        )
        self._session_event(state, "accepted", version=int(reply["version"]["version"]))
        return encode({"version": reply["version"]})

    def _session_event(self, state: ls.SessionState, what: str, **extra: Any) -> None:
        cfg = state.config
        body = {"session_id": cfg.session_id, "what": what, "iteration": state.answers, "done": state.done}
        self._event("session", {**body, "pending": state.pending.iteration if state.pending else None, **extra})

    def report(self, payload: bytes | None) -> bytes:
        """Time and entropy ratios and each task's path before and after (computed once per answer)."""
        doc = decode(payload)
        state = self._state(read_text(doc, "session_id", max_len=64))
        sid, cfg = state.config.session_id, state.config
        with self._lock(sid):
            cached = self._reports.get(sid)
            if cached is None or cached[0] != state.answers:
                planner = self.planner_of(cfg.map_hash, cfg.spec_id, cfg.spec_version)
                estimate = np.array(self._learned(state)["estimate"], dtype=np.float64)
                cached = (state.answers, session_report(state, planner, estimate))
                self._reports[sid] = cached
        return encode({"session_id": sid, "iteration": state.answers, **cached[1]})

    def list_sessions(self, payload: bytes | None) -> bytes:
        rows = [
            {
                "session_id": sid,
                "spec_id": s.config.spec_id,
                "spec_version": s.config.spec_version,
                "strategy": s.config.strategy,
                "iteration": s.answers,
                "budget": s.config.budget,
                "done": s.done,
                "tasks": len(s.config.tasks),
            }
            for sid, s in sorted(self.sessions.items())
        ]
        return encode({"sessions": rows})

    def robot_paths(self, payload: bytes | None) -> bytes:
        return encode({"robots": self.robots.paths()})
