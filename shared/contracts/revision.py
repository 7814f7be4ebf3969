"""What a learning session concluded and what accepting it would do: the report before and after,
the revision per constraint and rule, each affected robot's path now and after (replies of the
learner's ``session/report``, ``session/revision`` and ``session/preview``)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from shared.contracts.base import Contract
from shared.contracts.common import Id


class RegionView(Contract):
    task_id: str
    posterior: float
    travel_time: float
    weights: list[float]


class PathBrief(Contract):
    travel_time: float
    violations: list[str]
    poses: list[list[float]]


class TaskReport(Contract):
    task_id: str
    before: PathBrief
    after: PathBrief
    changed: bool


class BeforeAfter(Contract):
    before: float
    after: float


class SessionReport(Contract):
    """Thesis 5.2.4 ratios and each task's path before (rules obeyed) and after (the estimate)."""

    session_id: str
    iteration: int
    time_ratio: BeforeAfter
    entropy_ratio: BeforeAfter
    tasks: list[TaskReport]
    tasks_converged: int


Status = Literal["kept hard", "made soft", "learned", "kept"]


class ConstraintOutcome(Contract):
    """What a session concluded about one constraint, in its unit and in words."""

    index: int
    label: str
    rule_id: str
    rule_name: str
    kind: Literal["enter", "speeding", "against", "follow"]
    sign: Literal[1, -1]
    unit: str
    status: Status = Field(
        description="kept hard: robots avoid it whenever they can; made soft: they break it when that saves more"
        " than its weight; learned: a lane's reward the answers moved (its interval over F is narrower than"
        " its bounds, or the revision moved its worth with the rules it was asked with); kept: a lane's reward"
        " no answer bounded and the revision left as it was, or a penalty no answer touched that the session's"
        " version had soft already"
    )
    weight: float | None = Field(
        description="the revised weight; none for a penalty kept hard (its weight is a bound, not a learned number:"
        " robots avoid it whenever they can; the written number is in Revision.weights)"
    )
    interval: list[float] | None = None
    posterior_std: float | None = None
    asked: bool = Field(description="whether any answered pair differed in this constraint")
    words: str


class RuleOutcome(Contract):
    rule_id: str
    rule_name: str
    status: Status
    words: str
    constraints: list[int] = Field(description="indices of the rule's constraints")


class Revision(Contract):
    """The revised specification a session would write (``POST /sessions/{id}/accept``)."""

    session_id: str
    spec_id: str
    spec_version: int
    iteration: int
    strategy: str
    ended_because: str | None
    conflicts: list[int]
    weights: list[float]
    constraints: list[ConstraintOutcome]
    rules: list[RuleOutcome]
    regions: list[RegionView] = Field(default_factory=list)


class RobotPreview(Contract):
    """A robot's path under the specification it drives now and under the revised one."""

    robot_id: str
    task_id: str
    before: PathBrief
    after: PathBrief
    changed: bool


class AcceptPreview(Contract):
    """What accepting would do: the revision and every affected robot's new path (exactly what is
    sent); the robots on the spec that other sessions hold are sent nothing (``held``)."""

    revision: Revision
    robots: list[RobotPreview]
    held: dict[str, str] = Field(
        default_factory=dict,
        description="robots assigned to the spec that another session holds (robot: session): accepting"
        " sends them nothing, they drive that session's paths until it releases them",
    )


class SessionPreview(Contract):
    session_id: Id
