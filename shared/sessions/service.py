"""The learning-session application (thesis Algorithm 1 with the user on the loop).

Every query shown and every answer received is appended to the session's log before it
takes effect, so that a restarted service rebuilds every session exactly (:meth:`replay`).
Requests are validated before anything is written. Each session has its own lock and its
own strategy object; different sessions never wait for each other.

A session over for good is kept as its summary, folded only when asked for
(:mod:`shared.sessions.settled`).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from shared.contracts.base import encode
from shared.contracts.common import ConstraintInfo
from shared.contracts.events import SessionNotice
from shared.contracts.learner import SessionCreate, SessionSummary, SessionView
from shared.contracts.log import AnswerEvent, FinishedEvent
from shared.contracts.revision import AcceptPreview, Revision, SessionReport
from shared.contracts.store import SpecVersionMsg
from shared.errors import Conflict, NotFound, PrefleetError
from shared.learning import session as ls
from shared.learning.strategies import Strategy, make_strategy
from shared.planning.memo import MemoPlanner, PlanMemo
from shared.sessions.accept import revision_of
from shared.sessions.corrections import CorrectionSessions
from shared.sessions.feedback import SessionFeedback
from shared.sessions.fleet import as_driven
from shared.sessions.lifecycle import SessionLifecycle, check_free, holders, utc_now
from shared.sessions.order import FleetOrder
from shared.sessions.ports import EventLog, Notifier, Planners, RobotSink, SessionPlanner, SpecSource
from shared.sessions.report import session_report
from shared.sessions.request import session_config
from shared.sessions.settled import SettledSessions
from shared.sessions.views import notes, session_view

log = logging.getLogger(__name__)

QUERY_PLAN_ENTRIES = 2048
"""Optimal paths the sessions' queries keep for the next queries, all sessions together
(:class:`~shared.planning.memo.MemoPlanner`; a warehouse path of 100-200 states holds 5-10 KB, so
at most about 20 MB). Sessions on the same spec version start from the same feasible set, so
their first queries share weights, and tasks between the same points share paths."""


@dataclass
class Runtime:
    """One session in memory: its folded state, its strategy object, its lock, its memos."""

    state: ls.SessionState
    strategy: Strategy
    lock: threading.RLock = field(default_factory=threading.RLock)
    learned: tuple[int, bool, dict[str, object]] | None = None  # (answers, detail, estimate and summary)
    report: tuple[int, SessionReport] | None = None
    shown: tuple[tuple[int, int, int], ls.SessionState] | None = None  # corrections: paths in the rules' terms
    said: dict[tuple[str, int], str] = field(default_factory=dict)  # the rules each set-aside answer's note names
    settled: bool = False  # its log ends with its summary (it is over for good)


class SessionService:
    """Create, answer, inspect, report, accept and replay learning sessions."""

    def __init__(
        self,
        *,
        events: EventLog,
        specs: SpecSource,
        planners: Planners,
        robots: RobotSink,
        notify: Notifier,
        new_id: Callable[[], str],
        now: Callable[[], str] = utc_now,
    ) -> None:
        self.events, self.specs, self.planners, self.robots, self.notify = events, specs, planners, robots, notify
        self.new_id, self.now = new_id, now  # session ids; the time now, ISO 8601 (when a session is closed)
        self._sessions: dict[str, Runtime] = {}  # the sessions folded: every unsettled one, a few settled
        self._guard = threading.Lock()
        self._weights: dict[tuple[str, int], tuple[float | None, ...] | None] = {}  # per spec version
        self.quarantined: dict[str, str] = {}
        self.plans = PlanMemo(QUERY_PLAN_ENTRIES)  # the paths the sessions' queries planned
        self.feedback = SessionFeedback(self)  # corrections, previews, modifications, proposed rules (10.2)
        self.corrections = CorrectionSessions(self)  # what differs for the corrections strategy (chapter 9)
        self.lifecycle = SessionLifecycle(self)  # accepting and closing, and the robots sessions hold
        self.order = FleetOrder(self)  # one send of a spec's fleet paths at a time, newest version last
        self.settled = SettledSessions(self)  # sessions over for good, kept as their summaries

    # -- plumbing ---------------------------------------------------------------------------
    def _runtime(self, session_id: str) -> Runtime:
        rt = self.settled.find(session_id)
        if rt is None:
            raise NotFound("learning session", session_id)
        return rt

    @staticmethod
    def _settled_runtime(state: ls.SessionState) -> Runtime:
        return Runtime(state, make_strategy(state.config), settled=True)

    def _planner(self, cfg: ls.SessionConfig) -> SessionPlanner:
        """The planner the session learns on: its spec version's rules (on a robot type's learned
        lattice if it has a style), or its cost map (corrections)."""
        if cfg.cells_m is not None:
            return self.planners.planner(cfg.spec_id, cfg.spec_version, cells_m=cfg.cells_m)
        return self.planners.planner(cfg.spec_id, cfg.spec_version, cfg.style)

    def _query_planner(self, cfg: ls.SessionConfig) -> MemoPlanner:
        """The session's planner behind the sessions' memo: a (task, weights) pair a session
        planned on the same spec version and lattice is not planned again."""
        style = "" if cfg.style is None else f"{cfg.style.robot_type}@{cfg.style.version}:{cfg.style.control_set}"
        scope = f"{cfg.spec_id}@{cfg.spec_version}|{cfg.map_hash}|{style}|{cfg.cells_m!r}".encode()
        return MemoPlanner(self._planner(cfg), self.plans, scope, monotone=cfg.cells_m is None)

    def _constraints(self, cfg: ls.SessionConfig) -> list[ConstraintInfo]:
        """The rules' constraints (of the spec version on the session's lattice; a corrections
        session's spec too, for what it shows next to its cells), each ``initial`` the weight robots
        drive the version with (:func:`~shared.sessions.fleet.as_driven`)."""
        table = self.planners.planner(cfg.spec_id, cfg.spec_version, cfg.style).constraints().constraints
        return as_driven(self._learned_weights(cfg.spec_id, cfg.spec_version), table)

    def _learned_weights(self, spec_id: str, version: int) -> tuple[float | None, ...] | None:
        """A spec version's learned weights, fetched once: versions are immutable."""
        key = (spec_id, version)
        with self._guard:
            if key in self._weights:
                return self._weights[key]
        got = self.specs.version(spec_id, version).weights
        learned = None if got is None else tuple(got)
        with self._guard:
            self._weights[key] = learned
        return learned

    def _append(self, session_id: str, idem_key: str, kind: str, event: object) -> None:
        self.events.append(session_id, idem_key, kind, encode(event))  # type: ignore[arg-type]

    @property
    def open_sessions(self) -> int:
        with self._guard:
            return sum(1 for rt in self._sessions.values() if not rt.state.done)

    def _learned(self, rt: Runtime, detail: bool) -> dict[str, object]:
        """Estimate, strategy summary and the notes on answers set aside, computed once per answer
        count (again for more detail); each note's rules once, when its answer is first set aside."""
        memo = rt.learned
        if memo is None or memo[0] != rt.state.answers or (detail and not memo[1]):
            estimate = rt.strategy.final_weights(rt.state)
            summary = rt.strategy.summary(rt.state, detail=detail)
            dropped = list(summary.get("conflicts", []))  # type: ignore[call-overload]
            said = notes(self._shown(rt), self._constraints(rt.state.config), dropped, rt.said)
            memo = rt.learned = (rt.state.answers, detail, {"estimate": estimate.tolist(), **summary, "notes": said})
        data = memo[2]
        return data if detail else {k: v for k, v in data.items() if k != "intervals"}

    def _ensure_pending(self, rt: Runtime) -> None:
        """An open session without a pending query (its planners were unavailable) gets one now."""
        if not rt.state.done and rt.state.pending is None:
            self._advance(rt)

    def _view(self, rt: Runtime, detail: bool = False) -> SessionView:
        return session_view(self._shown(rt), self._constraints(rt.state.config), self._learned(rt, detail))

    def _shown(self, rt: Runtime) -> ls.SessionState:
        """The state as views show it (a corrections session's paths in its rules' terms)."""
        return rt.state if rt.state.config.cells_m is None else self.corrections.shown(rt)

    def _publish(self, state: ls.SessionState, indices: list[int], reason: str) -> None:
        cfg = state.config
        for i in indices:
            for robot in cfg.robots.get(cfg.tasks[i].task_id, ()):
                self.robots.publish(
                    robot,
                    cfg.spec_id,
                    cfg.spec_version,
                    state.best[i].result,
                    reason,
                    session=cfg.session_id,
                    style=cfg.style,
                )

    def _notice(self, rt: Runtime, what: str, version: int | None = None) -> SessionView:
        view = self._view(rt)
        s = rt.state
        self.notify.session_changed(
            SessionNotice(
                session_id=s.config.session_id,
                what=what,  # type: ignore[arg-type]
                iteration=s.answers,
                done=s.done,
                pending=s.pending.iteration if s.pending else None,
                version=version,
                view=view,
            )
        )
        return view

    def _advance(self, rt: Runtime) -> None:
        """Pose the next query (logged first), or close the session with the reason."""
        state = rt.state
        sid = state.config.session_id
        if state.done:
            if state.ended_because is None:
                self._finish(rt, "budget spent: every query of the session was answered")
            return
        q = ls.confirming_query(state) or rt.strategy.propose(state, self._query_planner(state.config))
        q = q or self.feedback.revision_query(rt)
        if q is None:
            self._finish(rt, "no new path: every path the strategy can find was shown already")
            return
        self._append(sid, ls.query_key(state, q.iteration), "query", ls.query_event(q))
        rt.state = ls.pose_query(state, q)

    def _finish(self, rt: Runtime, reason: str) -> None:
        self._append(rt.state.config.session_id, "finished", "finished", FinishedEvent(reason=reason))
        rt.state = ls.finish(rt.state, reason)

    # -- operations -------------------------------------------------------------------------
    def create(self, req: SessionCreate) -> SessionView:
        """Validate, plan each task's initial path (under the weights robots drive the version with:
        every rule obeyed unless a session learned them), log, and pose the query of iteration 1."""
        cfg, w0 = session_config(req, self.specs, self.planners, self.new_id)
        sid, tasks = cfg.session_id, cfg.tasks
        existing = self.settled.find(sid)
        if existing is not None:
            if not same_request(existing.state.config, cfg):
                raise Conflict(f"session {sid} exists with other parameters; choose another session_id")
            return self._view(existing)
        check_free(cfg, self.lifecycle.held())  # before planning; again with the registration below
        [p0] = self._query_planner(cfg).plan_batch(list(tasks), w0[None, :])  # errors are refused before any write
        initial = tuple(ls.Candidate(w0, r) for r in p0)
        rt = Runtime(ls.start(cfg, initial), make_strategy(cfg))
        with rt.lock:
            with self.lifecycle.gate, self._guard:  # no fleet path is being sent while it takes its robots
                if sid in self._sessions or self.settled.taken(sid):
                    raise Conflict(f"session {sid} was created meanwhile")
                check_free(cfg, holders(self._sessions.values()))  # no other creation took its robots meanwhile
                self._sessions[sid] = rt
            try:
                self._append(sid, "created", "created", ls.created_event(cfg, initial))
            except BaseException:
                with self._guard:
                    self._sessions.pop(sid, None)
                raise
            start = (
                "every rule obeyed"
                if self._learned_weights(cfg.spec_id, cfg.spec_version) is None
                else (f"the weights {cfg.spec_id} version {cfg.spec_version} learned")
            )
            self._publish(rt.state, list(range(len(tasks))), f"session start: {start}")
            self._advance(rt)
            return self._notice(rt, "created")

    def status(self, session_id: str, *, detail: bool = False) -> SessionView:
        rt = self._runtime(session_id)
        with rt.lock:
            self._ensure_pending(rt)
            return self._view(rt, detail)

    def answer(self, session_id: str, iteration: int, choice: str) -> SessionView:
        """Apply an answer to the pending query (logged first) and pose the next query."""
        rt = self._runtime(session_id)
        with rt.lock:
            self._ensure_pending(rt)
            state = rt.state
            if iteration <= state.answers:  # a retry: the same answer is acknowledged, another is refused
                _, _, _, given = state.answered[iteration - 1]
                if given != choice:
                    raise Conflict(f"iteration {iteration} of session {session_id} was answered {given!r} already")
                return self._view(rt)
            doubt = self._doubt(rt, choice)
            ls.answer(state, iteration, choice, doubt)  # validate before logging
            event = AnswerEvent(iteration=iteration, choice=choice, doubt=doubt)  # type: ignore[arg-type]
            self._append(session_id, f"answer:{iteration}", "answer", event)
            rt.state = ls.answer(state, iteration, choice, doubt)
            changed = [i for i, (old, new) in enumerate(zip(state.best, rt.state.best, strict=True)) if old is not new]
            if changed and rt.state.config.publish != "on accept":
                what = "approved the path shown" if choice == "fine" else "preferred a new path"
                self._publish(rt.state, changed, f"operator {what} (iteration {iteration})")
            self._advance(rt)
            return self._notice(rt, "answered")

    def _doubt(self, rt: Runtime, choice: str) -> str | None:
        """Why the answer to the pending query should be confirmed before it counts, if it should.

        Under the ``at once`` policy nothing is confirmed. Otherwise an answer is asked again when
        it contradicts the answers so far (the strategy says so), or when it approves a new path:
        one wrong answer would otherwise send robots a path worse for the site.
        """
        q, cfg = rt.state.pending, rt.state.config
        if q is None or q.confirms is not None or cfg.publish == "at once":
            return None
        contradiction = rt.strategy.contradiction(rt.state, q, choice)
        if contradiction is not None:
            return contradiction
        if choice == "b":
            return f"it approves a new path for task {cfg.tasks[q.task_index].task_id}"
        return None

    def report(self, session_id: str) -> SessionReport:
        """Thesis 5.2.4 figures before and after, computed once per answer count."""
        rt = self._runtime(session_id)
        with rt.lock:
            if rt.report is None or rt.report[0] != rt.state.answers:
                estimate = np.asarray(self._learned(rt, False)["estimate"], dtype=np.float64)
                cfg = rt.state.config
                if cfg.cells_m is not None:
                    report = self.corrections.report(rt, estimate)
                else:
                    w0 = np.array([c.initial for c in self._constraints(cfg)], dtype=np.float64)
                    report = session_report(rt.state, self._planner(cfg), estimate, initial=w0)
                rt.report = (rt.state.answers, report)
            return rt.report[1]

    def revision(self, session_id: str) -> Revision:
        """Each rule learned, kept hard or made soft, with its weight, interval and sentence."""
        rt = self._runtime(session_id)
        with rt.lock:
            cfg = rt.state.config
            if cfg.cells_m is not None:
                return self.corrections.revision(rt)
            return revision_of(
                rt.state,
                self._constraints(rt.state.config),
                self._learned(rt, True),
                self._query_planner(rt.state.config),
            )

    def preview(self, session_id: str) -> AcceptPreview:
        """What :meth:`accept` would write and send (:class:`~shared.sessions.lifecycle.SessionLifecycle`)."""
        return self.lifecycle.preview(session_id)

    def accept(self, session_id: str, author: str, iteration: int | None = None) -> SpecVersionMsg:
        """Write the revision as a new version, send the previewed paths, release the robots."""
        return self.lifecycle.accept(session_id, author, iteration)

    def close(self, session_id: str, author: str, role: str, reason: str = "") -> SessionView:
        """End the session unaccepted and release its robots."""
        return self.lifecycle.close(session_id, author, role, reason)

    def names_robots(self, session_id: str) -> bool:
        """Whether the session names robots (closing it moves them)."""
        return any(self._runtime(session_id).state.config.robots.values())

    def sessions(self, after: str | None = None, limit: int | None = None) -> list[SessionSummary]:
        """Summaries in session id order: those after the id ``after`` (None: from the first), at
        most ``limit`` (None: every one); settled sessions from their summaries."""
        return self.settled.listing(after, limit)

    # -- replay -----------------------------------------------------------------------------
    def replay(self) -> int:
        """Rebuild every logged session; a log that cannot be folded is quarantined, not fatal.

        A settled session is kept as the summary its log ends with, not folded; a session over for
        good whose log has no summary yet (written before summaries were, or its store did not
        answer) gets it now. No planning happens here: :meth:`heal` then gives every open session
        whose last answer was logged without its next query that query. Returns how many sessions
        were taken back, settled ones included.
        """
        rebuilt = settled_now = 0
        for sid, settled in self.events.sessions():
            if settled is not None and self.settled.admit(sid, settled):
                rebuilt += 1
                continue
            try:
                state = ls.replay(ls.parse_event(kind, body) for kind, body in self.events.read(sid))
                rt = Runtime(state, make_strategy(state.config))
            except PrefleetError as exc:
                self.quarantined[sid] = exc.message
                log.error("session %s quarantined: its log cannot be replayed: %s", sid, exc.message)
                continue
            with self._guard:
                self._sessions[sid] = rt
            settled_now += self.settled.retire(rt)  # one by one: a start cut short keeps what it settled
            rebuilt += 1
        seen: dict[tuple[str, int], SpecVersionMsg | None] = {}  # spec versions looked up
        for rt in list(self._sessions.values()):
            try:
                self.lifecycle.settle(rt, seen)
            except PrefleetError as exc:  # the store does not answer: the session stays as its log says
                sid = rt.state.config.session_id
                log.warning("session %s: its accept could not be looked up: %s", sid, exc.message)
                continue
            settled_now += self.settled.retire(rt)  # an accept found now may have ended it
        if settled_now:
            log.info("%d session(s) over for good settled: their logs end with their summaries now", settled_now)
        return rebuilt

    def heal(self) -> int:
        """Pose the missing query of every open session without one (after :meth:`replay`, once
        planners answer); returns how many got one. Status and answers do the same on demand."""
        with self._guard:
            runtimes = list(self._sessions.values())
        healed = 0
        for rt in runtimes:
            with rt.lock:
                if rt.state.done or rt.state.pending is not None:
                    continue
                try:
                    self._ensure_pending(rt)
                except PrefleetError as exc:
                    log.warning("session %s has no pending query yet: %s", rt.state.config.session_id, exc.message)
                    continue
                healed += 1
        return healed


def same_request(a: ls.SessionConfig, b: ls.SessionConfig) -> bool:
    """Two session configurations ask for the same session (an idempotent retry)."""
    return (
        a.spec_id == b.spec_id
        and a.spec_version == b.spec_version
        and a.tasks == b.tasks
        and dict(a.robots) == dict(b.robots)
        and a.style == b.style
        and (a.strategy, a.budget, a.seed, a.subset, a.eps, a.p_hat, a.publish, a.cells_m, a.lam)
        == (b.strategy, b.budget, b.seed, b.subset, b.eps, b.p_hat, b.publish, b.cells_m, b.lam)
    )
