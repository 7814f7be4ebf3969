"""The events of a learning session's log (appended to spec_store, folded by the session core)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from shared.contracts.base import Contract, Floats, Ints
from shared.contracts.common import Id, Name, PlanResultMsg, TaskMsg, Version
from shared.contracts.learner import SessionSummary
from shared.contracts.planner import CostMapMsg, StyleRef

Choice = Literal["a", "b", "same", "fine"]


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
    cells_m: float | None = None  # the corrections strategy: cost-map cell side (m)
    lam: float | None = None  # the corrections strategy: lambda of eq. 9.12
    cost_map: CostMapMsg | None = None  # the corrections strategy: the cells and primitives it learns


class QueryEvent(Contract):
    """Query ``iteration``: task ``task_index``, paths ``a`` and ``b`` (no ``b``: one path shown, Algorithm 7)."""

    iteration: Annotated[int, Field(ge=1)]
    task_index: Annotated[int, Field(ge=0)]
    a: CandidateMsg
    b: CandidateMsg | None = None
    confirms: int | None = None  # the query whose answer this one asks again


class AnswerEvent(Contract):
    iteration: Annotated[int, Field(ge=1)]
    choice: Choice
    doubt: Annotated[str, Field(max_length=500)] | None = None  # why the answer waits for a confirmation


class CorrectionEvent(Contract):
    """The operator corrected query ``iteration``: ``correction`` beats each path shown (10.2).

    ``explained``: the specification's feasible set holds weights making it cheaper than each
    (else its comparisons wait for a modification and a rule is proposed).
    """

    iteration: Annotated[int, Field(ge=1)]
    task_index: Annotated[int, Field(ge=0)]
    correction: CandidateMsg
    explained: bool = True


class PathFeatures(Contract):
    """A path (edges of the lattice) with its time (s) and features under a spec version."""

    edges: Ints
    travel_time: float
    phi: Floats


class ModificationEvent(Contract):
    """The session continues under ``spec_version`` of its spec (10.2), on the same lattice.

    Every path of the session re-evaluated under the new version (``paths``), its weight bounds
    and initial weights, and for each new weight the index of the old one it continues (``carry``,
    -1 for a new constraint). ``unexplained``: iterations whose corrections the new version cannot
    explain either. ``proposal_id``/``decision``: the proposed rule whose acceptance made it.
    """

    spec_version: Version
    lower: Floats
    upper: Floats
    initial: Floats
    carry: Ints
    paths: list[PathFeatures]
    unexplained: list[int] = Field(default_factory=list)
    edge_violation: Floats | None = None
    author: Name = ""
    proposal_id: int | None = None
    decision: Literal["accept", "edit"] | None = None


class ProposalEvent(Contract):
    """A rule proposed after the correction of ``iteration`` could not be explained (10.2)."""

    proposal_id: Annotated[int, Field(ge=1)]
    iteration: Annotated[int, Field(ge=1)]
    rule: dict[str, Any] = Field(description="a GeoJSON Feature: an avoid_zone polygon, map-frame metres")
    weight: float = Field(description="the mean learned cell weight above the prior inside it, s per m")
    cells: Annotated[int, Field(ge=1)]


class ProposalDecisionEvent(Contract):
    """A proposed rule rejected (accepting or editing one is a :class:`ModificationEvent`)."""

    proposal_id: Annotated[int, Field(ge=1)]
    decision: Literal["reject"]
    author: Name = ""


class FinishedEvent(Contract):
    """The session's queries are over (budget spent, or no new path), and why."""

    reason: Annotated[str, Field(max_length=500)]


class AcceptedEvent(Contract):
    """The session's revision was written as ``version`` of its spec by ``author`` at ``at``: the
    session takes no more answers and holds no robots."""

    version: Version
    author: Name
    at: Annotated[str, Field(max_length=40)]


class CloseEvent(Contract):
    """``author`` closed the session at ``at`` without accepting it (the ``finished`` event, by
    contrast, records that its queries ran out): it takes no more answers and holds no robots."""

    author: Name
    at: Annotated[str, Field(max_length=40)]
    reason: Annotated[str, Field(max_length=500)] = ""


class ReleasedEvent(Contract):
    """The release of an accepted or closed session's robots was sent and the paths it sent stored
    (each robot went back to its fleet task, was told to stop, or kept the accepted path): a
    restarted learner does not send it again. ``robots``: the robots the session names."""

    robots: Annotated[list[Id], Field(max_length=10_000)]


class SettledEvent(Contract):
    """The session is over for good (accepted or closed, and its robots' release, if it names
    any, sent): ``summary`` is what lists show of it. A learner starting takes the summary from
    this last event of the log instead of folding the whole log; the session is folded when it
    is first asked for. Folding it changes nothing."""

    summary: SessionSummary


SETTLED = "settled"  # the kind of :class:`SettledEvent`, the last of a finished session's log

EVENT_TYPES: dict[str, type[Contract]] = {
    "created": CreatedEvent,
    "query": QueryEvent,
    "answer": AnswerEvent,
    "correction": CorrectionEvent,
    "modification": ModificationEvent,
    "proposal": ProposalEvent,
    "proposal-decision": ProposalDecisionEvent,
    "finished": FinishedEvent,
    "closed": FinishedEvent,  # its name in logs written before "finished"
    "accepted": AcceptedEvent,
    "close": CloseEvent,
    "released": ReleasedEvent,
    SETTLED: SettledEvent,
}
