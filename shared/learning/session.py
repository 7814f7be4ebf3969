"""A learning session as a fold over its events (thesis Algorithm 1, user on the loop).

Events, in log order: ``created`` (configuration and each task's initial best path P0),
then ``query`` (iteration i: task j, path ``a`` = the task's current best, path ``b`` = a
new candidate) and ``answer`` (``a``, ``b`` or ``same``) alternating, and finally ``closed``.
An answer adds the half-space(s) of thesis eq. 4.5 to the feasible set, and a preferred ``b``
becomes the task's best path. :func:`replay` rebuilds a session from its log exactly; no
planning happens while folding.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from shared.contracts.base import Contract, decode
from shared.contracts.common import PlanResultMsg, TaskMsg
from shared.contracts.log import EVENT_TYPES, AnswerEvent, CandidateMsg, ClosedEvent, CreatedEvent, QueryEvent
from shared.contracts.planner import StyleRef
from shared.errors import Conflict, InvalidInput
from shared.learning import defaults
from shared.learning.feedback import HalfSpaces, indifference, preference
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]
CHOICES = ("a", "b", "same")


@dataclass(frozen=True, eq=False)
class Candidate:
    """A weight vector and its optimal path for one task."""

    weights: FloatArray
    result: PlanResult


@dataclass(frozen=True, eq=False)
class SessionConfig:
    session_id: str
    spec_id: str
    spec_version: int
    map_hash: str
    tasks: tuple[Task, ...]
    robots: Mapping[str, tuple[str, ...]]  # task id -> robots driving it
    strategy: str
    budget: int
    seed: int
    lower: FloatArray
    upper: FloatArray
    eps: float = defaults.EPS_S  # seconds, thesis eq. 4.5
    subset: int = defaults.SUBSET  # |L'| of thesis Algorithm 4: tasks considered per query
    p_hat: float = defaults.P_HAT  # accuracy the probabilistic strategies assume (thesis eqs. 6.2, 7.6)
    edge_violation: FloatArray | None = None  # per constraint, the median violation of one edge (s, m or 1)
    publish: str = defaults.PUBLISH  # when approved paths reach robots (defaults.PUBLISH_POLICIES)
    style: StyleRef | None = None  # plan on a robot type's control-set lattice (thesis ch. 8), else the spec's

    @property
    def dim(self) -> int:
        return int(self.lower.shape[0])


@dataclass(frozen=True, eq=False)
class Query:
    iteration: int
    task_index: int
    a: Candidate
    b: Candidate
    confirms: int | None = None  # the query whose answer this one asks again


@dataclass(frozen=True, eq=False)
class Doubt:
    """An answer waiting for its confirmation: its half-spaces are held back and its path not yet approved.

    The same pair is asked again until two answers agree; the outvoted answers are dropped.
    """

    original: int
    task_index: int
    a: Candidate
    b: Candidate
    reason: str
    votes: tuple[tuple[int, str], ...]  # (iteration, choice), the original first

    def winner(self) -> str | None:
        """The choice two answers agree on, if any."""
        choices = [c for _, c in self.votes]
        return next((c for c in choices if choices.count(c) >= 2), None)


@dataclass(frozen=True, eq=False)
class SessionState:
    config: SessionConfig
    best: tuple[Candidate, ...]
    feasible: HalfSpaces
    answers: int = 0
    pending: Query | None = None
    closed: str | None = None
    last_task: int | None = None
    initial: tuple[Candidate, ...] = ()  # each task's P0 (every rule obeyed)
    shown: tuple[tuple[int, Candidate], ...] = ()  # (task index, candidate) of every query posed
    row_answer: tuple[int, ...] = ()  # the iteration whose answer added each row of ``feasible``
    answered: tuple[tuple[int, Candidate, Candidate, str], ...] = ()  # (task, a, b, choice) per answer
    doubt: Doubt | None = None
    overruled: tuple[int, ...] = ()  # answers outvoted by the answers confirming them

    @property
    def done(self) -> bool:
        return self.closed is not None or (self.answers >= self.config.budget and self.doubt is None)

    def set_aside(self) -> set[int]:
        """Iterations whose answers do not count (yet): outvoted, or waiting for a confirmation."""
        held = {it for it, _ in self.doubt.votes} if self.doubt is not None else set()
        return held | set(self.overruled)

    def active(self) -> tuple[HalfSpaces, tuple[int, ...]]:
        """The learned half-spaces that count, with the iteration of each row."""
        aside = self.set_aside()
        keep = np.array([it not in aside for it in self.row_answer], dtype=bool)
        rows = tuple(it for it in self.row_answer if it not in aside)
        return HalfSpaces(self.feasible.a[keep], self.feasible.b[keep]), rows

    def evidence(self) -> list[tuple[int, int, Candidate, Candidate, str]]:
        """(iteration, task, a, b, choice) of every answer that counts."""
        aside = self.set_aside()
        return [(it, *x) for it, x in enumerate(self.answered, start=1) if it not in aside]

    def estimate(self) -> FloatArray:
        """Weights of the best path last approved (P0's weights before any answer)."""
        return self.best[self.last_task if self.last_task is not None else 0].weights


def penalty_horizon(state: SessionState) -> float:
    """Twice the longest initial best path plus 1 s: no detour of the session's tasks takes longer (s)."""
    return 2.0 * max(c.result.travel_time for c in state.initial) + 1.0


def prior_upper(state: SessionState) -> FloatArray:
    """The highest weight that still matters for the session's tasks, per constraint.

    A penalty ``w_i`` with ``w_i m_i > H`` (``m_i`` the median violation of one edge, ``H`` the
    :func:`penalty_horizon`) makes violating even one edge's worth costlier than every detour of
    the session's tasks, so the priors and samples of the strategies stop there (penalties in s per
    unit of violation, capped by the bounds of thesis 5.2.2). Rewards keep their upper bound 0.
    """
    cfg = state.config
    m = cfg.edge_violation if cfg.edge_violation is not None else np.ones(cfg.dim)
    return np.minimum(cfg.upper, penalty_horizon(state) / np.maximum(m, 1e-9))


def start(config: SessionConfig, initial: tuple[Candidate, ...]) -> SessionState:
    if len(initial) != len(config.tasks):
        raise InvalidInput("initial", f"one initial path per task ({len(config.tasks)})", len(initial))
    empty = HalfSpaces(np.zeros((0, config.dim)), np.zeros(0))
    return SessionState(config, initial, empty, initial=initial)


def pose_query(state: SessionState, query: Query) -> SessionState:
    if state.pending is not None:
        raise Conflict(f"session {state.config.session_id}: query {state.pending.iteration} is still unanswered")
    if query.iteration != state.answers + 1:
        raise Conflict(f"session {state.config.session_id}: next query is {state.answers + 1}, got {query.iteration}")
    return replace(state, pending=query, shown=(*state.shown, (query.task_index, query.b)))


def answer(state: SessionState, iteration: int, choice: str, doubt: str | None = None) -> SessionState:
    """Apply an answer to the pending query (thesis eq. 4.5; ``b`` preferred becomes the best).

    ``doubt`` (a reason) holds the answer back until it is confirmed: its half-spaces do not
    count and its path is not approved until a second answer to the same pair agrees with it
    (:class:`Doubt`). An answer to a confirming query is a vote; when two agree, the answers
    that disagree are overruled, and a ``b`` that won becomes the task's best path.
    """
    q = state.pending
    if q is None or q.iteration != iteration:
        pending = q.iteration if q is not None else None
        raise Conflict(f"session {state.config.session_id}: no pending query {iteration} (pending: {pending})")
    if choice not in CHOICES:
        raise InvalidInput("choice", "one of a, b, same", choice)
    if q.confirms is not None and (state.doubt is None or state.doubt.original != q.confirms):
        raise Conflict(f"session {state.config.session_id}: query {iteration} confirms no answer waiting for it")
    learned = answer_rows(q, choice, state.config.eps)
    feasible = HalfSpaces(np.vstack([state.feasible.a, learned.a]), np.concatenate([state.feasible.b, learned.b]))
    held, overruled, approve = state.doubt, state.overruled, choice == "b"
    if q.confirms is not None and held is not None:
        held = replace(held, votes=(*held.votes, (iteration, choice)))
        won = held.winner()
        if won is not None:
            overruled = (*overruled, *(it for it, c in held.votes if c != won))
            approve, held = won == "b", None
        else:
            approve = False
    elif doubt is not None:
        held, approve = Doubt(iteration, q.task_index, q.a, q.b, doubt, ((iteration, choice),)), False
    best = state.best
    if approve:
        best = (*best[: q.task_index], q.b, *best[q.task_index + 1 :])
    return replace(
        state,
        best=best,
        feasible=feasible,
        row_answer=(*state.row_answer, *([iteration] * learned.b.size)),
        answers=state.answers + 1,
        answered=(*state.answered, (q.task_index, q.a, q.b, choice)),
        pending=None,
        last_task=q.task_index if approve else state.last_task,
        doubt=held,
        overruled=overruled,
    )


def answer_rows(q: Query, choice: str, eps: float) -> HalfSpaces:
    """The half-spaces of eq. 4.5 an answer adds (two for "about the same")."""
    a, b = q.a.result, q.b.result
    if choice == "a":
        return preference(a.phi, a.travel_time, b.phi, b.travel_time, eps)
    if choice == "b":
        return preference(b.phi, b.travel_time, a.phi, a.travel_time, eps)
    return indifference(a.phi, a.travel_time, b.phi, b.travel_time)


def confirming_query(state: SessionState) -> Query | None:
    """The next query when an answer waits for its confirmation: the same pair again."""
    d = state.doubt
    if d is None or state.pending is not None:
        return None
    return Query(state.answers + 1, d.task_index, d.a, d.b, confirms=d.original)


def close(state: SessionState, reason: str) -> SessionState:
    return replace(state, closed=reason, pending=None)


# -- events in the log ----------------------------------------------------------------------
def candidate_msg(c: Candidate) -> CandidateMsg:
    return CandidateMsg(weights=c.weights, result=PlanResultMsg.of(c.result))


def candidate_of(m: CandidateMsg) -> Candidate:
    return Candidate(m.weights, m.result.result())


def created_event(config: SessionConfig, initial: tuple[Candidate, ...]) -> CreatedEvent:
    return CreatedEvent(
        session_id=config.session_id,
        spec_id=config.spec_id,
        spec_version=config.spec_version,
        map_hash=config.map_hash,
        tasks=[TaskMsg.of(t) for t in config.tasks],
        robots={k: list(v) for k, v in config.robots.items()},
        strategy=config.strategy,
        budget=config.budget,
        seed=config.seed,
        lower=config.lower,
        upper=config.upper,
        eps=config.eps,
        subset=config.subset,
        p_hat=config.p_hat,
        edge_violation=config.edge_violation,
        publish=config.publish,
        style=config.style,
        initial=[candidate_msg(c) for c in initial],
    )


def query_event(q: Query) -> QueryEvent:
    return QueryEvent(
        iteration=q.iteration, task_index=q.task_index, a=candidate_msg(q.a), b=candidate_msg(q.b), confirms=q.confirms
    )


def config_of(e: CreatedEvent) -> tuple[SessionConfig, tuple[Candidate, ...]]:
    config = SessionConfig(
        session_id=e.session_id,
        spec_id=e.spec_id,
        spec_version=e.spec_version,
        map_hash=e.map_hash,
        tasks=tuple(t.task() for t in e.tasks),
        robots={k: tuple(v) for k, v in e.robots.items()},
        strategy=e.strategy,
        budget=e.budget,
        seed=e.seed,
        lower=e.lower,
        upper=e.upper,
        eps=e.eps,
        subset=e.subset,
        p_hat=e.p_hat,
        edge_violation=e.edge_violation,
        publish=e.publish or "at once",  # logs written before the policy existed published at once
        style=e.style,
    )
    return config, tuple(candidate_of(c) for c in e.initial)


def fold(state: SessionState | None, event: Contract) -> SessionState:
    """Apply one logged event (thesis Algorithm 1, one step)."""
    if isinstance(event, CreatedEvent):
        if state is not None:
            raise Conflict("a session is created once")
        return start(*config_of(event))
    if state is None:
        raise InvalidInput("events", "a log starting with a 'created' event", type(event).__name__)
    if isinstance(event, QueryEvent):
        if event.task_index >= len(state.config.tasks):
            raise InvalidInput(
                "task_index", f"a task of the session (0..{len(state.config.tasks) - 1})", event.task_index
            )
        query = Query(event.iteration, event.task_index, candidate_of(event.a), candidate_of(event.b), event.confirms)
        return pose_query(state, query)
    if isinstance(event, AnswerEvent):
        return answer(state, event.iteration, event.choice, event.doubt)
    if isinstance(event, ClosedEvent):
        return close(state, event.reason)
    raise InvalidInput("kind", "created, query, answer or closed", type(event).__name__)


def parse_event(kind: str, body: bytes) -> Contract:
    """A logged event from its kind and msgpack body."""
    model = EVENT_TYPES.get(kind)
    if model is None:
        raise InvalidInput("kind", "one of " + ", ".join(EVENT_TYPES), kind)
    return decode(body, model)


def replay(events: Iterable[Contract]) -> SessionState:
    state: SessionState | None = None
    for event in events:
        state = fold(state, event)
    if state is None:
        raise InvalidInput("events", "at least the 'created' event")
    return state
