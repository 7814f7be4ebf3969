"""Contract types shared by several services: poses, tasks, plans, maps, lattices, constraints."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from shared.contracts.base import Cells, Contract, Floats, Floats2, Ints
from shared.lattice.config import GraphConfig, LatticeConfig, RoadmapConfig
from shared.maps.grid import OccupancyGrid, PointOfInterest
from shared.planning.task import PlanResult, Pose, Task
from shared.rules.measure import DEFAULT_MODE, FeatureMode

# An id: 1-64 letters, digits, ``_ . -``, starting with a letter or digit; the one rule both the
# contracts (:data:`Id`) and the bus keys (:func:`shared.keys.check_id`) check, a whole string.
ID_CHARS = r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}"
Id = Annotated[str, Field(min_length=1, max_length=64, pattern=f"^{ID_CHARS}$")]
MapHash = Annotated[str, Field(min_length=64, max_length=64, pattern=r"^[0-9a-f]{64}$")]
Text = Annotated[str, Field(max_length=2000)]
Name = Annotated[str, Field(max_length=200)]
Version = Annotated[int, Field(ge=1, le=2**53)]
PAGE_DEFAULT = 100  # rows of a page of a list endpoint when the caller names no limit
PAGE_MAX = 1000  # rows of a page of a list endpoint at most
Coordinate = Annotated[float, Field(ge=-1e7, le=1e7, allow_inf_nan=False)]


class PoseMsg(Contract):
    """A map-frame position in metres, with optional heading index (x 45 degrees) and speed level."""

    x: Coordinate
    y: Coordinate
    heading: Annotated[int, Field(ge=0, le=7)] | None = None
    speed: Annotated[int, Field(ge=0, le=64)] | None = None

    @classmethod
    def of(cls, p: Pose) -> PoseMsg:
        return cls(x=float(p.x), y=float(p.y), heading=p.heading, speed=p.speed)

    def pose(self) -> Pose:
        return Pose(self.x, self.y, self.heading, self.speed)


class TaskMsg(Contract):
    """Drive from ``start`` to ``goal``."""

    task_id: Annotated[str, Field(min_length=1, max_length=200)]
    start: PoseMsg
    goal: PoseMsg

    @classmethod
    def of(cls, t: Task) -> TaskMsg:
        return cls(task_id=t.task_id, start=PoseMsg.of(t.start), goal=PoseMsg.of(t.goal))

    def task(self) -> Task:
        return Task(self.task_id, self.start.pose(), self.goal.pose())


class PlanResultMsg(Contract):
    """One optimal path: states, edges, primitives, arrival times (s), time (s), features, cost (s)."""

    task_id: Annotated[str, Field(max_length=200)]
    states: Ints
    edges: Ints
    primitives: Ints
    arrival: Floats
    travel_time: float
    phi: Floats
    cost: float
    poses: Floats2

    @classmethod
    def of(cls, r: PlanResult) -> PlanResultMsg:
        """The message of a planner's own result: its arrays are typed already, so they are not
        validated again here (the receiver validates what it decodes)."""
        poses = r.poses if r.poses.ndim == 2 else np.zeros((0, 4))
        return cls.model_construct(
            task_id=r.task_id,
            states=r.states,
            edges=r.edges,
            primitives=r.primitives,
            arrival=r.arrival,
            travel_time=float(r.travel_time),
            phi=r.phi,
            cost=float(r.cost),
            poses=poses,
        )

    def result(self) -> PlanResult:
        return PlanResult(
            self.task_id,
            self.states,
            self.edges,
            self.primitives,
            self.arrival,
            self.travel_time,
            self.phi,
            self.cost,
            self.poses,
        )


class RobotPathMsg(Contract):
    """What a robot receives: the whole path to drive now (no poses: stop), and why it changed.

    Each message replaces the one before; ``seq`` orders them: a robot drives the message with
    the highest ``seq`` it has seen and drops one that is not higher (a reply to
    ``robots/current`` that crossed a newer publication, say). Only seqs of one robot compare.
    """

    robot_id: Id
    spec_id: Id
    spec_version: int
    task_id: str
    times: Floats = Field(description="seconds from the start, one per pose")
    poses: Floats2 = Field(description="(n, 4): x m, y m, heading rad, speed m/s; none: stop")
    reason: str
    seq: Annotated[int, Field(ge=0, le=2**53)] = Field(
        default=0,
        description="increases with every message to this robot, also across restarts of the learner"
        " (0: sent before messages carried one)",
    )


class PointOfInterestMsg(Contract):
    name: Annotated[str, Field(min_length=1, max_length=200)]
    x: Coordinate
    y: Coordinate
    kind: Annotated[str, Field(max_length=64)] = "poi"


class GridMsg(Contract):
    """An occupancy grid: int8 cells (row 0 at the bottom), metres per cell, origin (m), places."""

    name: Name
    cells: Cells
    resolution: Annotated[float, Field(gt=0, le=100)]
    origin: Annotated[list[Coordinate], Field(min_length=2, max_length=2, description="x, y in metres")]
    pois: Annotated[list[PointOfInterestMsg], Field(max_length=10_000)] = Field(default_factory=list)

    @classmethod
    def of(cls, g: OccupancyGrid) -> GridMsg:
        return cls(
            name=g.name,
            cells=g.cells,
            resolution=float(g.resolution),
            origin=[float(g.origin[0]), float(g.origin[1])],
            pois=[PointOfInterestMsg(name=p.name, x=p.x, y=p.y, kind=p.kind) for p in g.points_of_interest],
        )

    def grid(self) -> OccupancyGrid:
        pois = tuple(PointOfInterest(p.name, p.x, p.y, p.kind) for p in self.pois)
        return OccupancyGrid(self.cells.copy(), self.resolution, (self.origin[0], self.origin[1]), pois, self.name)


class LatticeSettings(Contract):
    """The motion graph a site plans on (see :mod:`shared.lattice.config` for every field's meaning).

    ``kind`` lattice: the state lattice (x, y, 8 headings, speed levels); roadmap: the grid
    multigraph of thesis chapters 4-6 (``connectivity`` 4 or 8, ``speeds_mps`` all moving).
    """

    kind: Literal["lattice", "roadmap"] = "lattice"
    step_m: Annotated[float, Field(gt=0, le=50)]
    headings: Literal[8, 1] = 8
    speeds_mps: Annotated[list[Annotated[float, Field(ge=0, le=20)]], Field(min_length=1, max_length=8)]
    max_turn_speed_mps: Annotated[float, Field(ge=0, le=20)] | None = None
    rotate_rad_s: Annotated[float, Field(ge=0, le=20)] | None = None
    footprint_radius_m: Annotated[float, Field(ge=0, le=10)]
    feature_samples: Annotated[int, Field(ge=1, le=16)]
    connectivity: Literal[4, 8] | None = None
    features: FeatureMode = Field(
        default=DEFAULT_MODE, description="how violations are measured: time (s), length (m) or count (edges)"
    )

    @classmethod
    def of(cls, c: GraphConfig, features: FeatureMode = DEFAULT_MODE) -> LatticeSettings:
        if isinstance(c, LatticeConfig):
            return cls(
                features=features,
                kind="lattice",
                step_m=c.step_m,
                headings=8,
                speeds_mps=list(c.speeds_mps),
                max_turn_speed_mps=c.max_turn_speed_mps,
                rotate_rad_s=c.rotate_rad_s,
                footprint_radius_m=c.footprint_radius_m,
                feature_samples=c.feature_samples,
            )
        return cls(
            features=features,
            kind="roadmap",
            step_m=c.step_m,
            headings=1,
            speeds_mps=list(c.speeds_mps),
            footprint_radius_m=c.footprint_radius_m,
            feature_samples=c.feature_samples,
            connectivity=c.connectivity,  # type: ignore[arg-type]
        )

    def config(self) -> GraphConfig:
        """The validated core configuration (raises :class:`~shared.errors.InvalidInput`)."""
        if self.kind == "lattice":
            base = LatticeConfig()
            return LatticeConfig(
                step_m=self.step_m,
                speeds_mps=tuple(self.speeds_mps),
                max_turn_speed_mps=base.max_turn_speed_mps
                if self.max_turn_speed_mps is None
                else self.max_turn_speed_mps,
                rotate_rad_s=base.rotate_rad_s if self.rotate_rad_s is None else self.rotate_rad_s,
                footprint_radius_m=self.footprint_radius_m,
                feature_samples=self.feature_samples,
            )
        return RoadmapConfig(
            step_m=self.step_m,
            speeds_mps=tuple(self.speeds_mps),
            footprint_radius_m=self.footprint_radius_m,
            feature_samples=self.feature_samples,
            connectivity=self.connectivity or 8,
        )


class ConstraintInfo(Contract):
    """One constraint of a spec version on its lattice: what a weight means and its bounds.

    ``lower``/``upper`` are the bounds of thesis 5.2.2 in ``unit`` (seconds of travel per
    unit of the feature: per second spent violating, per metre, or per violating edge).
    """

    index: int
    rule_id: str
    rule_name: str
    label: str
    kind: Literal["enter", "speeding", "against", "follow"]
    sign: Literal[1, -1]
    lower: float
    upper: float
    initial: float
    unit: str
    edge_violation: float = Field(
        default=1.0, description="the median violation of one violating edge, in the feature's unit (s, m or 1)"
    )


class LatticeStats(Contract):
    """Size of a built motion graph."""

    states: int
    edges: int
    nbytes: int
    build_s: float
