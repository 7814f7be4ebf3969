"""A learning session as a fold over its events (thesis Algorithm 1, user on the loop).

Events, in log order: ``created`` (configuration and each task's initial best path P0),
then ``query`` (iteration i: task j, path ``a`` = the task's current best, path ``b`` = a
new candidate; or ``a`` alone, Algorithm 7) and its answer alternating, then ``finished`` when the
queries run out, then ``accepted`` (its revision written as a spec version) or ``close`` (a
user ended it unaccepted); after either the session takes no answers and holds no robots, and
``released`` last records that its robots were sent their release.
An answer is a choice (``a``, ``b``, ``same``; ``fine`` for a single path) or a ``correction``
(10.2). A choice adds the half-space(s) of thesis eq. 4.5 to the feasible set, and a preferred
``b`` becomes the task's best path; a correction ``Q`` adds "``Q`` over each shown path" and
becomes the best path. A ``modification`` (10.2) moves the session to another version of its
spec: every path is re-evaluated under it (the results are in the event) and the feasible set
is rebuilt from every answer, so nothing the operator said is lost. ``proposal`` and
``proposal-decision`` record rules proposed from corrections and their rejection.
:func:`replay` rebuilds a session from its log exactly; no planning happens while folding.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from shared.contracts.base import Contract, decode
from shared.contracts.common import PlanResultMsg, TaskMsg
from shared.contracts.learner import Acceptance, Closure
from shared.contracts.log import (
    EVENT_TYPES,
    AcceptedEvent,
    AnswerEvent,
    CandidateMsg,
    CloseEvent,
    CorrectionEvent,
    CreatedEvent,
    FinishedEvent,
    ModificationEvent,
    ProposalDecisionEvent,
    ProposalEvent,
    QueryEvent,
    ReleasedEvent,
    SettledEvent,
)
from shared.contracts.planner import CostMapMsg
from shared.errors import Conflict, InvalidInput
from shared.learning import defaults
from shared.learning import modification as mod
from shared.learning.corrections.costmap import CostMapSpace, cost_map_of
from shared.learning.feedback import HalfSpaces, choice_rows, correction_rows
from shared.learning.lifecycle import ended, mark_accepted, mark_closed, mark_released, refuse_if_ended
from shared.learning.state import (
    Candidate,
    Corrected,
    Doubt,
    Proposed,
    Query,
    SessionConfig,
    SessionState,
    penalty_horizon,
    prior_upper,
)

__all__ = [
    "Candidate",
    "Corrected",
    "Doubt",
    "Proposed",
    "Query",
    "SessionConfig",
    "SessionState",
    "answer",
    "correct",
    "ended",
    "finish",
    "fold",
    "mark_accepted",
    "mark_closed",
    "mark_released",
    "penalty_horizon",
    "pose_query",
    "prior_upper",
    "refuse_if_ended",
    "replay",
    "start",
]

FloatArray = npt.NDArray[np.float64]
CHOICES = ("a", "b", "same")
SINGLE_CHOICES = ("fine",)  # the answer to one shown path that needs no correction (Algorithm 7, line 7)


def start(config: SessionConfig, initial: tuple[Candidate, ...]) -> SessionState:
    if len(initial) != len(config.tasks):
        raise InvalidInput("initial", f"one initial path per task ({len(config.tasks)})", len(initial))
    empty = HalfSpaces(np.zeros((0, config.dim)), np.zeros(0))
    return SessionState(config, initial, empty, initial=initial)


def pose_query(state: SessionState, query: Query) -> SessionState:
    if state.pending is not None:
        raise Conflict(f"session {state.config.session_id}: iteration {state.pending.iteration} is still unanswered")
    if query.iteration != state.answers + 1:
        raise Conflict(
            f"session {state.config.session_id}: the next iteration is {state.answers + 1}, got {query.iteration}"
        )
    return replace(state, pending=query, shown=(*state.shown, (query.task_index, query.b)))


def not_pending(state: SessionState, iteration: int) -> Conflict:
    """The conflict of an answer or correction to ``iteration`` when it is not the pending query,
    saying which query is pending, or that none is (the session is accepted, closed or done, or
    the next query is not posed yet)."""
    sid, q = state.config.session_id, state.pending
    why = ended(state)
    if why is not None:
        return Conflict(f"session {sid} is {state.lifecycle} ({why}): it takes no more answers")
    if q is not None:
        now = f"iteration {q.iteration} is pending"
    elif state.done:
        now = "the session is done"
    else:
        now = "no query is pending yet"
    return Conflict(f"session {sid}: iteration {iteration} is not pending ({now})")


def answer(state: SessionState, iteration: int, choice: str, doubt: str | None = None) -> SessionState:
    """Apply an answer to the pending query (thesis eq. 4.5; ``b`` preferred becomes the best).

    ``doubt`` (a reason) holds the answer back until it is confirmed: its half-spaces do not
    count and its path is not approved until a second answer to the same pair agrees with it
    (:class:`Doubt`). An answer to a confirming query is a vote; when two agree, the answers
    that disagree are overruled, and a ``b`` that won becomes the task's best path.
    """
    q = state.pending
    if q is None or q.iteration != iteration:
        raise not_pending(state, iteration)
    if q.single:
        if choice not in SINGLE_CHOICES:
            raise InvalidInput("choice", "fine or a correction (one path is shown)", choice)
        best = (*state.best[: q.task_index], q.a, *state.best[q.task_index + 1 :])  # the path shown is approved
        return replace(
            state,
            best=best,
            answers=state.answers + 1,
            answered=(*state.answered, (q.task_index, q.a, q.a, choice)),
            pending=None,
            last_task=q.task_index,
        )
    if choice not in CHOICES:
        raise InvalidInput("choice", "one of a, b, same", choice)
    if q.confirms is not None and (state.doubt is None or state.doubt.original != q.confirms):
        raise Conflict(f"session {state.config.session_id}: iteration {iteration} confirms no answer waiting for it")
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


def correct(state: SessionState, iteration: int, correction: Candidate, *, explained: bool = True) -> SessionState:
    """Apply a correction ``Q`` to the pending query ``(A, B)`` (or its one path ``P``) (10.2).

    Adds the half-spaces ``Q`` over ``A`` and ``Q`` over ``B`` (eq. 4.5 with the session's
    ``eps``; only when ``explained``: a correction the specification cannot explain waits for a
    modification), makes ``Q`` the task's best path (robots drive it) and records it as shown, so no
    strategy proposes an equivalent path again. ``correction.weights`` are the weights the caller
    attributes to ``Q`` (e.g. a point of the new feasible set); ``Q`` need not be optimal for any.
    """
    q = state.pending
    if q is None or q.iteration != iteration:
        raise not_pending(state, iteration)
    record = Corrected(iteration, q.task_index, correction, q.paths, explained)
    rows = correction_rows(correction.result, [c.result for c in q.paths], state.config.eps) if explained else None
    feasible = state.feasible
    if rows is not None:
        feasible = HalfSpaces(np.vstack([feasible.a, rows.a]), np.concatenate([feasible.b, rows.b]))
    best = (*state.best[: q.task_index], correction, *state.best[q.task_index + 1 :])
    return replace(
        state,
        best=best,
        feasible=feasible,
        row_answer=(*state.row_answer, *([iteration] * (0 if rows is None else rows.b.size))),
        answers=state.answers + 1,
        answered=(*state.answered, (q.task_index, q.a, q.b, "correct")),
        corrections=(*state.corrections, record),
        shown=(*state.shown, (q.task_index, correction)),
        pending=None,
        last_task=q.task_index,
    )


def answer_rows(q: Query, choice: str, eps: float) -> HalfSpaces:
    """The half-spaces of eq. 4.5 an answer adds (two for "about the same")."""
    return choice_rows(q.a.result, q.b.result, choice, eps)


def confirming_query(state: SessionState) -> Query | None:
    """The next query when an answer waits for its confirmation: the same pair again."""
    d = state.doubt
    if d is None or state.pending is not None:
        return None
    return Query(state.answers + 1, d.task_index, d.a, d.b, confirms=d.original)


def finish(state: SessionState, reason: str) -> SessionState:
    """The session's queries are over (budget spent, or no new path): it takes no more answers."""
    return replace(state, ended_because=reason, pending=None)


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
        cells_m=config.cells_m,
        lam=config.lam if config.cells_m is not None else None,
        cost_map=cost_map_msg(config.cost_map) if config.cost_map is not None else None,
    )


def cost_map_msg(space: CostMapSpace) -> CostMapMsg:
    cm = space.cost_map
    return CostMapMsg(
        origin=list(cm.origin), cell_m=cm.cell_m, shape=list(cm.shape), rc=cm.rc, motions=list(space.motion_names)
    )


def cost_map_space(m: CostMapMsg) -> CostMapSpace:
    return CostMapSpace(
        cost_map_of((m.origin[0], m.origin[1]), m.cell_m, (m.shape[0], m.shape[1]), m.rc), tuple(m.motions)
    )


def query_key(state: SessionState, iteration: int) -> str:
    """The idempotency key of query ``iteration``: a modification withdraws a pending query, and the
    query posed again under the new version is another event (``query:<i>:<modifications>``)."""
    return f"query:{iteration}" if not state.history else f"query:{iteration}:{len(state.history)}"


def query_event(q: Query) -> QueryEvent:
    b = None if q.single else candidate_msg(q.b)
    return QueryEvent(iteration=q.iteration, task_index=q.task_index, a=candidate_msg(q.a), b=b, confirms=q.confirms)


def correction_event(iteration: int, task_index: int, q: Candidate, explained: bool) -> CorrectionEvent:
    return CorrectionEvent(iteration=iteration, task_index=task_index, correction=candidate_msg(q), explained=explained)


def proposal_of(e: ProposalEvent) -> Proposed:
    return Proposed(e.proposal_id, e.iteration, dict(e.rule), e.weight, e.cells)


def apply_modification(state: SessionState, e: ModificationEvent) -> SessionState:
    """Fold a :class:`ModificationEvent` (:func:`shared.learning.modification.modify`)."""
    moved = mod.modify(
        state,
        spec_version=e.spec_version,
        lower=e.lower,
        upper=e.upper,
        initial=e.initial,
        carry=e.carry,
        paths=[(p.edges, p.travel_time, p.phi) for p in e.paths],
        unexplained=set(e.unexplained),
        edge_violation=e.edge_violation,
    )
    if e.proposal_id is None:
        return moved
    status = "edited" if e.decision == "edit" else "accepted"
    return mod.decide(moved, e.proposal_id, status, e.spec_version)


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
        cells_m=e.cells_m,
        lam=e.lam if e.lam is not None else defaults.LAMBDA,
        cost_map=cost_map_space(e.cost_map) if e.cost_map is not None else None,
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
        a = candidate_of(event.a)
        single = event.b is None
        b = a if event.b is None else candidate_of(event.b)
        return pose_query(state, Query(event.iteration, event.task_index, a, b, single, event.confirms))
    if isinstance(event, AnswerEvent):
        return answer(state, event.iteration, event.choice, event.doubt)
    if isinstance(event, CorrectionEvent):
        pending = state.pending
        if pending is not None and pending.task_index != event.task_index:
            raise InvalidInput("task_index", f"the task of iteration {pending.iteration}", event.task_index)
        return correct(state, event.iteration, candidate_of(event.correction), explained=event.explained)
    if isinstance(event, ModificationEvent):
        return apply_modification(state, event)
    if isinstance(event, ProposalEvent):
        return mod.propose(state, proposal_of(event))
    if isinstance(event, ProposalDecisionEvent):
        return mod.decide(state, event.proposal_id, "rejected")
    if isinstance(event, FinishedEvent):
        return finish(state, event.reason)
    if isinstance(event, AcceptedEvent):
        return mark_accepted(state, Acceptance(version=event.version, by=event.author, at=event.at))
    if isinstance(event, CloseEvent):
        return mark_closed(state, Closure(by=event.author, at=event.at, reason=event.reason))
    if isinstance(event, ReleasedEvent):
        return mark_released(state)
    if isinstance(event, SettledEvent):
        return state  # a summary for lists: the events before it made the state
    raise InvalidInput("kind", "one of " + ", ".join(EVENT_TYPES), type(event).__name__)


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
