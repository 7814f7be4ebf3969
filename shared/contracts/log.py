"""The events of a learning session's log (appended to spec_store, folded by the session core)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from shared.contracts.base import Contract, Floats
from shared.contracts.common import Id, PlanResultMsg, TaskMsg
from shared.contracts.planner import StyleRef

Choice = Literal["a", "b", "same"]


class CandidateMsg(Contract):
    """A weight vector and its optimal path for one task."""

    weights: Floats
    result: PlanResultMsg


class CreatedEvent(Contract):
    session_id: Id
    spec_id: Id
    spec_version: Annotated[int, Field(ge=1)]
    map_hash: str
    tasks: Annotated[list[TaskMsg], Field(min_length=1)]
    robots: dict[str, list[str]]
    strategy: str
    budget: Annotated[int, Field(ge=0)]
    seed: int
    lower: Floats
    upper: Floats
    eps: float
    subset: Annotated[int, Field(ge=1)]
    p_hat: float
    edge_violation: Floats | None = None  # absent in logs written before violations had units
    publish: Annotated[str, Field(max_length=32)] | None = None
    style: StyleRef | None = None  # the robot type's lattice the session plans on (absent: the spec's own)
    initial: list[CandidateMsg]


class QueryEvent(Contract):
    iteration: Annotated[int, Field(ge=1)]
    task_index: Annotated[int, Field(ge=0)]
    a: CandidateMsg
    b: CandidateMsg
    confirms: int | None = None  # the query whose answer this one asks again


class AnswerEvent(Contract):
    iteration: Annotated[int, Field(ge=1)]
    choice: Choice
    doubt: Annotated[str, Field(max_length=500)] | None = None  # why the answer waits for a confirmation


class ClosedEvent(Contract):
    reason: Annotated[str, Field(max_length=500)]


EVENT_TYPES: dict[str, type[Contract]] = {
    "created": CreatedEvent,
    "query": QueryEvent,
    "answer": AnswerEvent,
    "closed": ClosedEvent,
}
