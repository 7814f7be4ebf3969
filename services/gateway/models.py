"""HTTP request bodies and the replies that exist only over HTTP (pydantic: they make the OpenAPI
schemas; unknown fields are refused). Replies that cross the bus use the bus contracts."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from shared.contracts.common import ConstraintInfo, LatticeSettings, PointOfInterestMsg
from shared.contracts.events import RobotStatus
from shared.contracts.learner import PathView, QueryView, RobotRecord
from shared.contracts.store import AssignmentMsg, SpecVersionMsg
from shared.learning import defaults
from shared.learning.registry import NAMES

Strategy = Literal[NAMES]  # type: ignore[valid-type]


class Strict(BaseModel):
    """An HTTP body: unknown fields refused, and no type coerced (``false`` or ``"7"`` is not a number)."""

    model_config = ConfigDict(extra="forbid", strict=True)


class GenerateMap(Strict):
    seed: int = Field(7, ge=0, le=2**32 - 1)
    width_m: float = Field(44.0, ge=30, le=400)
    height_m: float = Field(30.0, ge=22, le=400)
    lattice: LatticeSettings | None = None


class PointsOfInterest(Strict):
    points_of_interest: list[PointOfInterestMsg] = Field(max_length=10_000, description="x, y in metres")


class CreateSpec(Strict):
    spec_id: str = Field(min_length=1, max_length=64)
    map_hash: str = Field(min_length=64, max_length=64)
    geojson: dict[str, Any]
    message: str = Field("", max_length=2000)
    lattice: LatticeSettings | None = Field(None, description="default: the map's lattice")


class NewVersion(Strict):
    base_version: int = Field(ge=1, le=2**53)
    geojson: dict[str, Any]
    message: str = Field("", max_length=2000)
    lattice: LatticeSettings | None = Field(None, description="default: the base version's lattice")


class Revert(Strict):
    to_version: int = Field(ge=1, le=2**53)
    message: str | None = Field(None, max_length=2000)


class PoseIn(Strict):
    x: float = Field(ge=-1e7, le=1e7)
    y: float = Field(ge=-1e7, le=1e7)
    heading: int | None = Field(None, ge=0, le=7)
    speed: int | None = Field(None, ge=0, le=64)


class TaskIn(Strict):
    """A task between two points of interest of the map (``from``/``to``) or two poses."""

    task_id: str | None = Field(None, min_length=1, max_length=200)
    from_: str | None = Field(None, alias="from", max_length=200)
    to: str | None = Field(None, max_length=200)
    start: PoseIn | None = None
    goal: PoseIn | None = None


class AssignedStyle(Strict):
    """A driving style version as ``GET /fleet/assignments`` shows it, so the document can be sent back."""

    robot_type: str = Field(min_length=1, max_length=64)
    version: int = Field(ge=1, le=2**53)
    control_set: Literal["learned", "full"] = "learned"


class Assignment(Strict):
    robot_id: str = Field(min_length=1, max_length=64)
    spec_id: str = Field(min_length=1, max_length=64)
    task: TaskIn
    robot_type: str | None = Field(
        None, max_length=64, description="the robot drives with this type's latest driving style (learned set)"
    )
    style: AssignedStyle | None = Field(
        None, description="or this very style version (as GET /fleet/assignments shows it); not with robot_type"
    )


class Assignments(Strict):
    assignments: list[Assignment] = Field(max_length=10_000)


class PlanIn(Strict):
    spec_id: str = Field(min_length=1, max_length=64)
    version: int | None = Field(None, ge=1, le=2**53)
    tasks: list[TaskIn] = Field(min_length=1, max_length=200)
    weights: list[float] | None = Field(None, max_length=100_000)
    robot_type: str | None = Field(None, max_length=64, description="plan on this robot type's style lattice")
    control_set: Literal["learned", "full"] = Field("learned", description="with robot_type: which control set")


class CreateSession(Strict):
    session_id: str | None = Field(None, max_length=64)
    spec_id: str = Field(min_length=1, max_length=64)
    spec_version: int | None = Field(None, ge=1, le=2**53)
    tasks: list[TaskIn] = Field(min_length=1, max_length=1000)
    robots: dict[str, list[str]] = {}
    strategy: Strategy = Field("deterministic", description="see GET /strategies")
    policy: Literal[defaults.POLICIES] | None = Field(None, description=f"default {defaults.POLICY}")  # type: ignore[valid-type]
    subset: int | None = Field(None, ge=1, le=1000, description=f"|L'| (Algorithm 4), default {defaults.SUBSET}")
    budget: int | None = Field(None, ge=1, le=10_000, description=f"queries K, default {defaults.BUDGET}")
    seed: int | None = Field(None, ge=0, le=2**32 - 1, description=f"default {defaults.SEED}")
    p_hat: float | None = Field(None, description=f"assumed accuracy in (0.5, 1], default {defaults.P_HAT}")
    eps: float | None = Field(None, description=f"seconds (eq. 4.5), default {defaults.EPS_S}")
    cell_m: float | None = Field(None, description=f"corrections: cost-map cell side in m, default {defaults.CELL_M}")
    lam: float | None = Field(None, description=f"corrections: lambda of eq. 9.12, default {defaults.LAMBDA}")
    publish: Literal[defaults.PUBLISH_POLICIES] | None = Field(  # type: ignore[valid-type]
        None, description=f"when approved paths reach robots, default {defaults.PUBLISH}"
    )
    robot_type: str | None = Field(
        None, max_length=64, description="learn on this robot type's learned control set (its latest style)"
    )


Point = Annotated[tuple[float, float], Field(strict=False)]  # [x, y], a JSON array


class CorrectionIn(Strict):
    """A correction of the pending query: exactly one of ``via``, ``drawn`` or ``edges``."""

    via: list[Point] | None = Field(
        None, max_length=500, description="[[x, y], ...] m: the path passes these in order (snapped to the lattice)"
    )
    drawn: list[Point] | None = Field(
        None, max_length=500, description="[[x, y], ...] m: a drawn sub-path, joined to the shown path `of`"
    )
    of: Literal["a", "b"] | None = Field(
        None, description="the shown path a drawn sub-path is joined to (with `drawn` only; default a)"
    )
    edges: list[int] | None = Field(None, max_length=100_000, description="a previewed path: its `edges`, sent back")


class AcceptIn(Strict):
    iteration: int | None = Field(None, ge=0, le=2**31, description="the iteration previewed")


class CloseIn(Strict):
    reason: str = Field("", max_length=500, description="why the session is closed unaccepted (shown with it)")


class AnswerIn(Strict):
    """An answer: a ``choice`` (``a``, ``b``, ``same``; ``fine`` when one path is shown) or a ``correction``."""

    iteration: int = Field(ge=1, le=2**31)
    choice: Literal["a", "b", "same", "fine"] | None = None
    correction: CorrectionIn | None = None


class PreviewIn(Strict):
    iteration: int = Field(ge=1, le=2**31)
    correction: CorrectionIn


class ModificationIn(Strict):
    """The specification the session continues under: a version written already (``spec_version``),
    or a new one written now from ``base_version`` with ``geojson`` (as POST /specs/{id}/versions)."""

    spec_version: int | None = Field(None, ge=1, le=2**53)
    base_version: int | None = Field(None, ge=1, le=2**53)
    geojson: dict[str, Any] | None = None
    message: str = Field("", max_length=2000)


class ProposalDecisionIn(Strict):
    decision: Literal["accept", "edit", "reject"]
    rule: dict[str, Any] | None = Field(None, description="edit: the proposed rule as edited (a GeoJSON Feature)")


# -- replies that exist only over HTTP -------------------------------------------------------
class MapSummary(Strict):
    map_hash: str
    name: str
    rows: int
    cols: int
    resolution: float
    origin: list[float]
    points_of_interest: list[PointOfInterestMsg]
    lattice: LatticeSettings
    created: bool | None = None


class MapWithCells(MapSummary):
    cells: str = Field(description="int8 cells, base64, bottom row first")


class GeneratedMap(MapSummary):
    sample_spec: dict[str, Any]


class AssignmentsReply(Strict):
    assignments: list[AssignmentMsg]
    robots_updated: int = Field(description="robots sent something: a new path, or the order to stop")
    robots_stopped: list[str] = Field(description="robots told to stop (taken off the document)")
    robots_held: dict[str, str] = Field(
        default_factory=dict,
        description="robots a learning session holds (robot: session), sent nothing: they drive the session's"
        " paths until it is accepted or closed, then their tasks in this document",
    )


class PlanReply(Strict):
    spec_id: str
    version: int
    robot_type: str | None = None
    style_version: int | None = None
    control_set: Literal["learned", "full"] | None = None
    weights: list[float]
    constraints: list[ConstraintInfo]
    paths: list[PathView]


class PendingQuery(Strict):
    session_id: str
    done: bool
    iteration: int = Field(
        description="answers received so far (as in the session's status); answer with query.iteration, the next one"
    )
    budget: int
    query: QueryView | None = Field(description="the query to answer (its iteration is the one to send), if any")


class Me(Strict):
    name: str
    role: str
    actions: list[str] = Field(description="what this token may do (see shared/roles.py)")


class Health(Strict):
    status: Literal["ok"] = "ok"


class Ready(Strict):
    ready: bool
    services: dict[str, bool]


class ImportReply(Strict):
    """A Nav2 site stored: its map (route nodes as points of interest) and version 1 of its spec."""

    map: MapSummary
    spec: SpecVersionMsg
    rules: int


class StyleIn(Strict):
    """A driving style as ``DrivingStyle.to_dict`` writes it (``prefleet``'s Python API or a file)."""

    style: dict[str, Any] = Field(description="the style JSON (version 1): demonstrations, w_hat, control set")
    message: str = Field("", max_length=2000)
    base_version: int | None = Field(None, ge=1, le=2**53, description="the latest version this one replaces")


class ComparePlanIn(Strict):
    """Plan the same tasks on a robot type's full and learned control sets."""

    spec_id: str = Field(min_length=1, max_length=64)
    version: int | None = Field(None, ge=1, le=2**53)
    robot_type: str = Field(min_length=1, max_length=64)
    style_version: int | None = Field(None, ge=1, le=2**53, description="default: the robot type's latest")
    tasks: list[TaskIn] = Field(min_length=1, max_length=200)
    weights: list[float] | None = Field(None, max_length=100_000)


class PlansOnSet(Strict):
    control_set: Literal["learned", "full"]
    states: int
    edges: int
    paths: list[PathView]
    total_travel_time: float | None = Field(description="s, sum over the tasks (null if one is unreachable)")


class CompareReply(Strict):
    spec_id: str
    version: int
    robot_type: str
    style_version: int
    t_error: float | None = Field(description="the style's tau(E) on its neighbourhood (eq. 3.1)")
    weights: list[float]
    constraints: list[ConstraintInfo]
    sets: list[PlansOnSet]
    time_ratio: list[float | None] = Field(description="per task: learned travel time / full travel time")


class DrawnPrimitive(Strict):
    """One connection of a control set: from its start state to its end, along its trajectory."""

    start_heading_deg: float = Field(description="0 or 45")
    start_speed_mps: float
    end_x_m: float = Field(description="the end, metres ahead of the start (x) and to its left (y)")
    end_y_m: float
    end_heading_deg: float = Field(description="a multiple of 45")
    end_speed_mps: float
    points: list[list[float]] = Field(description="x, y in metres from the start: the trajectory's path")


class ControlSetDrawing(Strict):
    """A robot type's learned control set E (thesis 8.2): its connections with their paths."""

    robot_type: str
    version: int
    name: str
    k: int = Field(description="at most k connections per start state")
    connections: int
    t_error: float | None = Field(description="tau(E) of eq. 3.1; null for infinite")
    gap: float | None = Field(
        description="the solver's relative gap (t_error - bound) / t_error: 0 when E is proven optimal; null if"
        " not stored"
    )
    method: str | None = Field(description="how E was found (milp, greedy, cover), if stored")
    step_m: float = Field(description="the lattice step the connections are drawn on")
    speeds_mps: list[float] = Field(description="the speed levels")
    primitives: list[DrawnPrimitive]


class FleetRobot(RobotRecord):
    """The last path sent to a robot, and the last status it reported."""

    status: RobotStatus | None = Field(default=None, description="its last status report; null: none heard")
    status_age_s: float | None = Field(
        default=None, description="seconds since the gateway received that report; null: none heard"
    )


class RobotHeard(Strict):
    """A robot that reported its status but was sent no path."""

    robot_id: str
    status: RobotStatus
    status_age_s: float = Field(description="seconds since the gateway received its last report")


class FleetRobots(Strict):
    robots: list[FleetRobot] = Field(description="each robot sent a path: that path and its last status")
    without_path: list[RobotHeard] = Field(
        default_factory=list, description="robots heard on the bus that were sent no path"
    )
