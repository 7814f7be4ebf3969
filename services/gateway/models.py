"""HTTP request bodies (pydantic: they make the OpenAPI schemas; unknown fields are refused)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class GenerateMap(Strict):
    seed: int = 7
    width_m: float = Field(44.0, ge=30, le=400)
    height_m: float = Field(30.0, ge=22, le=400)


class CreateSpec(Strict):
    spec_id: str = Field(min_length=1, max_length=64)
    map_hash: str = Field(min_length=64, max_length=64)
    geojson: dict[str, Any]
    message: str = ""


class NewVersion(Strict):
    base_version: int = Field(ge=1)
    geojson: dict[str, Any]
    message: str = ""


class Revert(Strict):
    to_version: int = Field(ge=1)
    message: str | None = None


class PoseIn(Strict):
    x: float
    y: float
    heading: int | None = Field(None, ge=0, le=7)
    speed: int | None = Field(None, ge=0)


class TaskIn(Strict):
    """A task between two points of interest of the map (``from``/``to``) or two poses."""

    task_id: str | None = Field(None, max_length=200)
    from_: str | None = Field(None, alias="from")
    to: str | None = None
    start: PoseIn | None = None
    goal: PoseIn | None = None


class Assignment(Strict):
    robot_id: str = Field(min_length=1, max_length=64)
    spec_id: str = Field(min_length=1, max_length=64)
    task: TaskIn


class Assignments(Strict):
    assignments: list[Assignment]


class PlanIn(Strict):
    spec_id: str
    version: int | None = Field(None, ge=1)
    tasks: list[TaskIn] = Field(min_length=1, max_length=200)
    weights: list[float] | None = None


class CreateSession(Strict):
    session_id: str | None = Field(None, max_length=64)
    spec_id: str
    spec_version: int | None = Field(None, ge=1)
    tasks: list[TaskIn] = Field(min_length=1, max_length=1000)
    robots: dict[str, list[str]] = {}
    strategy: Literal["random", "deterministic", "merr", "regret", "regret-incremental", "mvr", "entropy"] = (
        "deterministic"
    )
    p_hat: float = Field(
        0.85, gt=0.5, le=1.0, description="user accuracy the probabilistic strategies assume (thesis eq. 6.2)"
    )
    policy: Literal["minSearch", "vertexSearch"] | None = None
    subset: int = Field(5, ge=1, le=1000, description="|L'|: tasks considered per query (thesis Algorithm 4)")
    budget: int = Field(20, ge=1, le=10_000)
    seed: int = 0


class AnswerIn(Strict):
    iteration: int = Field(ge=1)
    choice: Literal["a", "b", "same"]
