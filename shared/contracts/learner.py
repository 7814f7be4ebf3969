"""The learner's operations and what clients see of a learning session (what a session concluded,
its report and what accepting it would do: :mod:`shared.contracts.revision`)."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from shared.contracts.base import Contract, Floats, Floats2, Ints
from shared.contracts.common import ConstraintInfo, Id, Name, TaskMsg, Version
from shared.contracts.planner import StyleRef
from shared.contracts.revision import RegionView
from shared.contracts.store import FleetDoc, SpecVersionMsg

Choice = Literal["a", "b", "same", "fine"]


ProposalId = Annotated[int, Field(ge=1, le=2**31)]


class PathView(Contract):
    """What an operator sees of a path: duration (s), rules broken and followed, timed poses."""

    task_id: str
    travel_time: float
    cost: float | None = None
    violations: list[str] = Field(description="labels of the penalty constraints the path violates")
    follows: list[str] = Field(description="labels of the lanes the path follows (rewards)")
    phi: Floats
    times: Floats
    poses: Floats2 = Field(description="x m, y m, heading rad, speed m/s per state")

    def __eq__(self, other: object) -> bool:
        """Field by field, the arrays by value."""
        if not isinstance(other, PathView):
            return NotImplemented
        return all(
            np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b
            for a, b in zip(self.__dict__.values(), other.__dict__.values(), strict=True)
        )

    __hash__ = None  # type: ignore[assignment]  # arrays have no hash


class QueryView(Contract):
    """The pending query: path ``a`` is the task's current best path, ``b`` the new candidate.

    ``kind`` single (the corrections strategy, Algorithm 7): only ``a`` is shown, the current
    best path; the answer is a correction or ``fine``.
    """

    iteration: int
    task_index: int
    task_id: str
    kind: Literal["pair", "single"] = "pair"
    a: PathView
    b: PathView | None
    confirms: int | None = Field(default=None, description="the query whose answer this one asks again")
    why: str | None = Field(default=None, description="why an answer is asked again")


class ProposalView(Contract):
    """A rule proposed from a correction the specification could not explain (10.2)."""

    proposal_id: int
    iteration: int = Field(description="the query whose correction it explains")
    rule: dict[str, Any] = Field(description="GeoJSON Feature (avoid_zone), map-frame metres")
    weight: float = Field(description="learned extra cost inside, s per m (mean cell weight above the prior)")
    cells: int
    status: Literal["open", "accepted", "edited", "rejected"]
    spec_version: int | None = Field(description="the version written when it was accepted or edited")


class CostMapView(Contract):
    """What the corrections strategy learned (thesis 9.1): a weight per cell and per motion primitive.

    Cell ``j`` is the square ``[x0 + c cell_m, x0 + (c + 1) cell_m] x [y0 + r cell_m, ...]`` with
    ``(r, c) = rc[j]`` and ``(x0, y0) = origin``; ``w[j]`` its weight in s per m driven in it (1 is
    the prior: above a penalty, below a reward); ``u[l]`` the factor on primitive ``motions[l]``'s
    duration (>= 1).
    """

    origin: list[float]
    cell_m: float
    shape: list[int]
    rc: list[list[int]]
    w: list[float]
    motions: list[str]
    u: list[float]


class PosteriorView(Contract):
    mean: list[float]
    std: list[float]


Lifecycle = Literal["open", "done", "accepted", "closed"]
"""Where a session is: ``open`` (it takes answers), ``done`` (its queries are over; it waits to be
accepted or closed), ``accepted`` (its revision was written as a spec version) or ``closed`` (a user
ended it without accepting). An open or done session holds the robots it names; an accepted or
closed one holds none and takes no answers."""


class Acceptance(Contract):
    """Who accepted a session, when, and the version of its specification the accept wrote."""

    version: int
    by: str
    at: str = Field(description="ISO 8601, UTC")


class Closure(Contract):
    """Who closed a session without accepting it, when, and why."""

    by: str
    at: str = Field(description="ISO 8601, UTC")
    reason: str


class SessionView(Contract):
    """A session's status: configuration, pending query, what was learned, each task's best path."""

    remember_dump: ClassVar[bool] = True  # sent in the change notice and as the reply

    session_id: str
    spec_id: str
    spec_version: int
    strategy: str
    params: dict[str, float | int | str]
    tasks: list[TaskMsg]
    robots: dict[str, list[str]]
    iteration: int = Field(description="answers received")
    budget: int
    done: bool
    state: Lifecycle = Field(description="open, done, accepted or closed (an open or done session holds its robots)")
    ended_because: str | None = Field(
        description="why the session ended, when it did: its queries over, accepted, or closed unaccepted"
    )
    accepted: Acceptance | None = Field(default=None, description="the accept, once the session was accepted")
    closure: Closure | None = Field(default=None, description="who closed the session unaccepted, when and why")
    pending: QueryView | None
    estimate: list[float] = Field(description="learned weights, one per constraint (seconds per feature unit)")
    intervals: list[list[float]] | None = Field(
        default=None, description="[min, max] of each weight over the feasible set (deterministic; with detail=true)"
    )
    conflicts: list[int] = Field(
        default_factory=list, description="iterations whose answers were dropped as contradictory"
    )
    overruled: list[int] = Field(default_factory=list, description="answers outvoted by their confirmations")
    notes: list[str] = Field(default_factory=list, description="conflicts and overruled answers, in words")
    posterior: PosteriorView | None = None
    observations: int | None = None
    regions: list[RegionView] = Field(default_factory=list)
    constraints: list[ConstraintInfo]
    best: list[PathView] = Field(description="each task's best path approved so far (robots drive these)")
    corrections: list[int] = Field(default_factory=list, description="iterations answered by a correction")
    versions: list[int] = Field(
        default_factory=list, description="the spec versions the session ran under, oldest first (modifications)"
    )
    proposals: list[ProposalView] = Field(default_factory=list)
    cost_map: CostMapView | None = Field(default=None, description="the corrections strategy's learned weights")


PersonRole = Annotated[
    Annotated[str, Field(max_length=32)] | None,
    Field(description="the role of the person asking (the gateway's caller): the learner checks it again"),
]


class SessionCreate(Contract):
    session_id: Id | None = None
    spec_id: Id
    spec_version: Version | None = None
    tasks: Annotated[list[TaskMsg], Field(min_length=1, max_length=1000)]
    robots: dict[str, list[Id]] = Field(default_factory=dict)
    strategy: Annotated[str, Field(max_length=32)]
    policy: Annotated[str, Field(max_length=32)] | None = None
    budget: Annotated[int, Field(ge=1, le=10_000)] | None = None
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] | None = None
    subset: Annotated[int, Field(ge=1, le=1000)] | None = None
    p_hat: float | None = None
    eps: float | None = None
    cell_m: float | None = None
    lam: float | None = None
    publish: Annotated[str, Field(max_length=32)] | None = None
    style: StyleRef | None = Field(default=None, description="learn on a robot type's style lattice")
    role: PersonRole = None


class SessionRef(Contract):
    session_id: Id


class SessionStatus(Contract):
    session_id: Id
    detail: bool = False


class SessionAnswer(Contract):
    session_id: Id
    iteration: Annotated[int, Field(ge=1, le=2**31)]
    choice: Choice
    role: PersonRole = None


class CorrectionMsg(Contract):
    """An operator's correction of the pending query, before snapping (exactly one way given).

    ``via``: points (x, y in m) the path must pass in order (the cheapest lattice path through them
    under the session's current weights); ``drawn``: a drawn sub-path (x, y in m) joined to the
    shown path ``of`` where it leaves and rejoins it; ``edges``: a path already previewed (its
    lattice edges, as the preview returned them).
    """

    via: Annotated[Floats2, Field(description="[[x, y], ...] in metres")] | None = None
    drawn: Annotated[Floats2, Field(description="[[x, y], ...] in metres")] | None = None
    of: Literal["a", "b"] = "a"
    edges: Ints | None = None


class SessionCorrect(Contract):
    session_id: Id
    iteration: Annotated[int, Field(ge=1, le=2**31)]
    correction: CorrectionMsg
    role: PersonRole = None


class CorrectionPreview(Contract):
    """A correction snapped to the lattice, not sent: duration, rules it breaks, and its edges."""

    session_id: str
    iteration: int
    task_id: str
    path: PathView
    edges: list[int] = Field(description="send these back as the correction's edges to send this very path")
    explained: bool = Field(
        description="whether the specification can explain it (else sending it proposes a new rule)"
    )


class SessionModify(Contract):
    session_id: Id
    spec_version: Version
    author: Name = ""
    role: PersonRole = None


class ProposalDecide(Contract):
    session_id: Id
    proposal_id: ProposalId
    decision: Literal["accept", "edit", "reject"]
    rule: dict[str, Any] | None = Field(default=None, description="edit: the rule as the fleet manager edited it")
    author: Name = ""
    role: PersonRole = None


class SessionAccept(Contract):
    session_id: Id
    author: Name
    iteration: Annotated[int, Field(ge=0, le=2**31)] | None = Field(
        default=None, description="the iteration the caller previewed: a session changed since is a conflict"
    )
    role: PersonRole = None


class SessionAcceptReply(Contract):
    version: SpecVersionMsg


class SessionClose(Contract):
    """Close a session without accepting it: it takes no more answers and releases its robots.

    ``role`` is the role of the person closing it (the gateway's caller): a session that names
    robots is closed only by a role that may also assign robots.
    """

    session_id: Id
    author: Name
    role: Annotated[str, Field(max_length=32)]
    reason: Annotated[str, Field(max_length=500)] = ""


class SessionSummary(Contract):
    session_id: str
    spec_id: str
    spec_version: int
    strategy: str
    iteration: int
    budget: int
    done: bool
    state: Lifecycle
    accepted_version: int | None = Field(default=None, description="the version the accept wrote, if accepted")
    tasks: int


class SessionList(Contract):
    """Summaries in session id order: after the id ``after`` (None: from the first), at most
    ``limit`` (None: every one)."""

    after: Id | None = None
    limit: Annotated[int, Field(ge=1)] | None = None


class SessionListReply(Contract):
    sessions: list[SessionSummary]


class RobotsRefresh(Contract):
    spec_id: Id


class RobotsRefreshReply(Contract):
    """How many robots were planned, and which of them were sent something: a new path
    (``sent``) or the order to stop (``stopped``); a robot already driving its path gets nothing,
    and so does a robot a session holds (``held``, with the session)."""

    robots: int = Field(description="robots planned")
    sent: list[str] = Field(default_factory=list, description="robots sent a new path")
    stopped: list[str] = Field(default_factory=list, description="robots told to stop")
    held: dict[str, str] = Field(
        default_factory=dict,
        description="robots a learning session holds (robot: session), sent nothing: they drive the"
        " session's paths until it is accepted or closed, then their fleet tasks",
    )


class RobotsAssign(Contract):
    """A new fleet document: every task is planned before it is stored and the robots are sent
    their paths, so that a document with a task that cannot be planned changes nothing."""

    doc: FleetDoc


class RobotRecord(Contract):
    """The last path sent to a robot."""

    robot_id: str
    spec_id: str
    spec_version: int
    task_id: str
    duration_s: float
    reason: str
    published_at: float
    poses: list[list[float]] = Field(description="x, y in metres")
    held_by: str | None = Field(
        default=None,
        description="the learning session holding the robot now: it drives that session's paths, and new"
        " spec versions and fleet documents send it nothing until the session is accepted or closed",
    )
    seq: int = Field(default=0, description="the message's seq (RobotPathMsg.seq)")
    style: StyleRef | None = Field(
        default=None,
        description="the robot type's driving style (version and control set) the path was planned on;"
        " null: the spec version's own lattice (no style), or an order to stop",
    )


class RobotPaths(Contract):
    pass


class RobotPathsReply(Contract):
    robots: list[RobotRecord]


class ParamInfo(Contract):
    name: str
    kind: Literal["integer", "number", "choice"]
    default: float | int | str | None
    minimum: float | None = None
    maximum: float | None = None
    choices: list[str] = Field(default_factory=list)
    description: str


class StrategyInfo(Contract):
    name: str
    label: str
    thesis: str
    params: list[ParamInfo]
    query_kind: Literal["pair", "single"] = Field(
        default="pair",
        description="pair: two paths to choose from (or correct); single: one path to correct or approve"
        " (learning from corrections: it learns a cost map, not the rules' weights)",
    )


class StrategyList(Contract):
    pass


class StrategyListReply(Contract):
    strategies: list[StrategyInfo]
