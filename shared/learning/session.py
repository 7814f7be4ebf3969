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
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.errors import Conflict, InvalidInput
from shared.learning.feedback import HalfSpaces, indifference, preference
from shared.planning.task import PlanResult, Task
from shared.wire import (
    read_array,
    read_int,
    read_list,
    read_map,
    read_text,
    result_from_wire,
    result_to_wire,
    task_from_wire,
    task_to_wire,
)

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
    eps: float = 0.0
    subset: int = 5  # |L'| of thesis Algorithm 4: tasks considered per query
    p_hat: float = 0.85  # accuracy the probabilistic strategies assume (thesis eqs. 6.2, 7.6)

    @property
    def dim(self) -> int:
        return int(self.lower.shape[0])


@dataclass(frozen=True, eq=False)
class Query:
    iteration: int
    task_index: int
    a: Candidate
    b: Candidate


@dataclass(frozen=True, eq=False)
class SessionState:
    config: SessionConfig
    best: tuple[Candidate, ...]
    feasible: HalfSpaces
    answers: int = 0
    pending: Query | None = None
    closed: str | None = None
    last_task: int | None = None
    shown: tuple[tuple[int, Candidate], ...] = ()  # (task index, candidate) of every query posed
    row_answer: tuple[int, ...] = ()  # the iteration whose answer added each row of ``feasible``
    answered: tuple[tuple[int, Candidate, Candidate, str], ...] = ()  # (task, a, b, choice) per answer

    @property
    def done(self) -> bool:
        return self.closed is not None or self.answers >= self.config.budget

    def estimate(self) -> FloatArray:
        """Weights of the best path last approved (P0's weights before any answer)."""
        return self.best[self.last_task if self.last_task is not None else 0].weights


def penalty_horizon(state: SessionState) -> float:
    """Twice the longest best path plus 1 s: a penalty beyond it changes no optimal path (seconds)."""
    return 2.0 * max(c.result.travel_time for c in state.best) + 1.0


def start(config: SessionConfig, initial: tuple[Candidate, ...]) -> SessionState:
    if len(initial) != len(config.tasks):
        raise InvalidInput("initial", f"one initial path per task ({len(config.tasks)})", len(initial))
    empty = HalfSpaces(np.zeros((0, config.dim)), np.zeros(0))
    return SessionState(config, initial, empty)


def pose_query(state: SessionState, query: Query) -> SessionState:
    if state.pending is not None:
        raise Conflict(f"session {state.config.session_id}: query {state.pending.iteration} is still unanswered")
    if query.iteration != state.answers + 1:
        raise Conflict(f"session {state.config.session_id}: next query is {state.answers + 1}, got {query.iteration}")
    return replace(state, pending=query, shown=(*state.shown, (query.task_index, query.b)))


def answer(state: SessionState, iteration: int, choice: str) -> SessionState:
    """Apply an answer to the pending query (thesis eq. 4.5; ``b`` preferred becomes the best)."""
    q = state.pending
    if q is None or q.iteration != iteration:
        pending = q.iteration if q is not None else None
        raise Conflict(f"session {state.config.session_id}: no pending query {iteration} (pending: {pending})")
    if choice not in CHOICES:
        raise InvalidInput("choice", "one of a, b, same", choice)
    a, b = q.a.result, q.b.result
    eps = state.config.eps
    if choice == "a":
        learned = preference(a.phi, a.travel_time, b.phi, b.travel_time, eps)
    elif choice == "b":
        learned = preference(b.phi, b.travel_time, a.phi, a.travel_time, eps)
    else:
        learned = indifference(a.phi, a.travel_time, b.phi, b.travel_time)
    feasible = HalfSpaces(np.vstack([state.feasible.a, learned.a]), np.concatenate([state.feasible.b, learned.b]))
    best = state.best
    if choice == "b":
        best = (*best[: q.task_index], q.b, *best[q.task_index + 1 :])
    return replace(
        state,
        best=best,
        feasible=feasible,
        row_answer=(*state.row_answer, *([iteration] * learned.b.size)),
        answers=state.answers + 1,
        answered=(*state.answered, (q.task_index, q.a, q.b, choice)),
        pending=None,
        last_task=q.task_index if choice == "b" else state.last_task,
    )


def close(state: SessionState, reason: str) -> SessionState:
    return replace(state, closed=reason, pending=None)


# -- events on the wire ----------------------------------------------------------------------
def candidate_to_wire(c: Candidate) -> dict[str, Any]:
    return {"weights": c.weights, "result": result_to_wire(c.result)}


def candidate_from_wire(doc: object, where: str) -> Candidate:
    if not isinstance(doc, dict):
        raise InvalidInput(where.rstrip("."), "a candidate {weights, result}")
    return Candidate(
        read_array(doc, "weights", where=where, ndim=1), result_from_wire(doc.get("result"), f"{where}result.")
    )


def created_event(config: SessionConfig, initial: tuple[Candidate, ...]) -> dict[str, Any]:
    return {
        "session_id": config.session_id,
        "spec_id": config.spec_id,
        "spec_version": config.spec_version,
        "map_hash": config.map_hash,
        "tasks": [task_to_wire(t) for t in config.tasks],
        "robots": {k: list(v) for k, v in config.robots.items()},
        "strategy": config.strategy,
        "budget": config.budget,
        "seed": config.seed,
        "lower": config.lower,
        "upper": config.upper,
        "eps": config.eps,
        "subset": config.subset,
        "p_hat": config.p_hat,
        "initial": [candidate_to_wire(c) for c in initial],
    }


def query_event(q: Query) -> dict[str, Any]:
    return {
        "iteration": q.iteration,
        "task_index": q.task_index,
        "a": candidate_to_wire(q.a),
        "b": candidate_to_wire(q.b),
    }


def _config(doc: dict[str, Any]) -> tuple[SessionConfig, tuple[Candidate, ...]]:
    robots = read_map(doc, "robots")
    version, budget, seed = read_int(doc, "spec_version", lo=1), read_int(doc, "budget", lo=0), read_int(doc, "seed")
    assert version is not None and budget is not None and seed is not None
    config = SessionConfig(
        session_id=read_text(doc, "session_id", max_len=64),
        spec_id=read_text(doc, "spec_id", max_len=64),
        spec_version=version,
        map_hash=read_text(doc, "map_hash", max_len=64),
        tasks=tuple(task_from_wire(t, f"tasks[{i}].") for i, t in enumerate(read_list(doc, "tasks"))),
        robots={str(k): tuple(str(r) for r in v) for k, v in robots.items()},
        strategy=read_text(doc, "strategy"),
        budget=budget,
        seed=seed,
        lower=read_array(doc, "lower", ndim=1),
        upper=read_array(doc, "upper", ndim=1),
        eps=float(doc.get("eps", 0.0)),
        subset=int(doc.get("subset", 5)),
        p_hat=float(doc.get("p_hat", 0.85)),
    )
    initial = tuple(candidate_from_wire(c, f"initial[{i}].") for i, c in enumerate(read_list(doc, "initial")))
    return config, initial


def fold(state: SessionState | None, kind: str, doc: dict[str, Any]) -> SessionState:
    """Apply one logged event."""
    if kind == "created":
        if state is not None:
            raise Conflict("a session is created once")
        return start(*_config(doc))
    if state is None:
        raise InvalidInput("events", "a log starting with a 'created' event", kind)
    if kind == "query":
        it, ti = read_int(doc, "iteration", lo=1), read_int(doc, "task_index", lo=0)
        assert it is not None and ti is not None
        return pose_query(
            state, Query(it, ti, candidate_from_wire(doc.get("a"), "a."), candidate_from_wire(doc.get("b"), "b."))
        )
    if kind == "answer":
        it = read_int(doc, "iteration", lo=1)
        assert it is not None
        return answer(state, it, read_text(doc, "choice", max_len=8))
    if kind == "closed":
        return close(state, read_text(doc, "reason", max_len=500))
    raise InvalidInput("kind", "created, query, answer or closed", kind)


def replay(events: Iterable[tuple[str, dict[str, Any]]]) -> SessionState:
    state: SessionState | None = None
    for kind, doc in events:
        state = fold(state, kind, doc)
    if state is None:
        raise InvalidInput("events", "at least the 'created' event")
    return state
