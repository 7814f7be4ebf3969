"""Planner workers' operations: everything anyone needs from a motion graph.

Only planner workers build motion graphs and feature matrices. A request names a spec version;
the worker plans on that version's map and lattice (cached per map and lattice, features per
version). Edge ids refer to the graph of the version's (map, lattice): two versions with the
same map and lattice share them.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from shared.contracts.base import Contract, Floats, Floats2, Ints, Ints2
from shared.contracts.common import (
    ConstraintInfo,
    Id,
    LatticeSettings,
    LatticeStats,
    MapHash,
    PlanResultMsg,
    TaskMsg,
    Version,
)

MAX_PLANS = 20_000
MAX_POINTS = 500


class StyleRef(Contract):
    """A robot type's style version and which control set of it to plan on (thesis chapter 8).

    ``learned``: the style's control set ``E``; ``full``: every feasible connection ``B``, each
    with its trajectory optimal for the style's ``w_hat`` (the baseline ``E`` is compared with).
    """

    robot_type: Id
    version: Version
    control_set: Literal["learned", "full"] = "learned"


class SpecRef(Contract):
    """A spec version, the unit every planner operation works on, optionally on a robot type's lattice.

    Without ``style`` the version's own lattice is used; with it, the lattice of the style's
    control set on the version's map (edge durations are the trajectories' travel times).
    With ``cells_m`` the operation works on that lattice with the features of learning from
    corrections instead of its rules (thesis 9.1): one weight per cost-map cell of that side
    (metres driven in it) and one per motion primitive (its duration), weights ``[w, u - 1]``.
    """

    spec_id: Id
    spec_version: Version
    style: StyleRef | None = None
    cells_m: Annotated[float, Field(ge=0.05, le=20.0)] | None = None


class PlanBatch(Contract):
    """Tasks x weight rows (m x d, seconds per unit of each constraint's feature)."""

    spec: SpecRef
    tasks: Annotated[list[TaskMsg], Field(min_length=1, max_length=10_000)]
    weights: Floats2


class PlanBatchReply(Contract):
    """``results[k][j]``: weight row k, task j."""

    results: list[list[PlanResultMsg]]


class ConstraintsGet(Contract):
    spec: SpecRef


class ConstraintsReply(Contract):
    """The spec version's constraints on its lattice, in weight order, and the lattice built."""

    map_hash: str
    lattice: LatticeSettings
    constraints: list[ConstraintInfo]
    stats: LatticeStats


class PathEdges(Contract):
    """A path as the edge ids of the lattice it was planned on."""

    task_id: Annotated[str, Field(max_length=200)]
    edges: Ints


class Evaluate(Contract):
    """Features, time and cost of given paths under a spec version (and weights)."""

    spec: SpecRef
    paths: Annotated[list[PathEdges], Field(min_length=1, max_length=10_000)]
    weights: Floats | None = None


class EvaluatedPath(Contract):
    task_id: str
    travel_time: float
    phi: Floats
    cost: float | None


class EvaluateReply(Contract):
    paths: list[EvaluatedPath]


class Entropy(Contract):
    """Entropy ratios (thesis eqs. 5.4-5.6) of weight rows on the version's graph."""

    spec: SpecRef
    weights: Floats2


class EntropyReply(Contract):
    ratios: list[float]


class StyleLearn(Contract):
    """Learn a driving style from demonstrated drives on a stored map (thesis 8.2.5).

    Each demonstration is ``n x 5`` timed poses ``t, x, y, heading, speed`` (s, m, m, rad, m/s).
    ``neighbourhood`` and ``family`` are the forms of ``Neighbourhood.to_dict`` and
    ``Family.to_dict`` (default: the 1 m neighbourhood and the default family).
    """

    name: Annotated[str, Field(min_length=1, max_length=200)]
    map_hash: MapHash
    demonstrations: Annotated[list[Floats2], Field(min_length=1, max_length=50)]
    k: Annotated[int, Field(ge=1, le=10_000)] = 50
    samples: Annotated[int, Field(ge=1, le=1000)] = 10
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 1
    time_limit_s: Annotated[float, Field(gt=0, le=50)] = 10.0
    neighbourhood: dict[str, Any] | None = None
    family: dict[str, Any] | None = None
    owner: Id | None = Field(
        default=None,
        description="the caller's liveliness token alive/style-job/<owner> (shared.keys.style_job):"
        " the worker stops learning, with a cancelled error, once the token is gone",
    )


class StyleLearnReply(Contract):
    style: dict[str, Any] = Field(description="the learned style as DrivingStyle.to_dict writes it")


class Snap(Contract):
    """Snap an operator's correction of ``task`` to the lattice under ``weights`` (thesis 9.1).

    Exactly one of: ``via`` (points x, y in m: the cheapest path through them in order),
    ``drawn`` (a drawn sub-path, joined to the path ``shown``: it leaves and rejoins it at its
    states nearest the first and last drawn points) or ``edges`` (a path already snapped, checked
    to be connected and to run from the task's start to its goal).
    """

    spec: SpecRef
    task: TaskMsg
    weights: Floats
    via: Floats2 | None = None
    drawn: Floats2 | None = None
    shown: Ints | None = None
    edges: Ints | None = None


class SnapReply(Contract):
    result: PlanResultMsg


class CostMapGet(Contract):
    """The cost map and motion primitives of a ``cells_m`` spec reference."""

    spec: SpecRef


class CostMapMsg(Contract):
    """Cells of the cost map (row, col from ``origin``, side ``cell_m``) and the primitives' names.

    Weight ``j < |M|`` is cell ``rc[j]``'s, weight ``|M| + l`` primitive ``motions[l]``'s.
    """

    origin: Annotated[list[float], Field(min_length=2, max_length=2)]
    cell_m: float
    shape: Annotated[list[int], Field(min_length=2, max_length=2)]
    rc: Ints2
    motions: list[str]

    @property
    def dim(self) -> int:
        return int(self.rc.shape[0]) + len(self.motions)
