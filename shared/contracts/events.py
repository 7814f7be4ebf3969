"""What services publish: spec announcements, robot paths, and change notices for server push."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from shared.contracts.base import Contract, Problem
from shared.contracts.common import Coordinate, Id, RobotPathMsg, Version
from shared.contracts.learner import RobotRecord, SessionView


class SpecAnnouncement(Contract):
    """A new spec version was written (published by spec_store)."""

    spec_id: Id
    version: int
    map_hash: str
    author: str


class SessionNotice(Contract):
    """A session changed: its new state, so that clients need not fetch it."""

    kind: Literal["session"] = "session"
    session_id: str
    what: Literal["created", "answered", "corrected", "modified", "decided", "accepted", "closed"]
    iteration: int
    done: bool
    pending: int | None
    version: int | None = None
    view: SessionView


class RobotCurrent(Contract):
    """A robot asks for the path it should drive now (the robot is the last segment of the key)."""


class RobotCurrentReply(Contract):
    path: RobotPathMsg | None = Field(description="none: the robot has no path yet")


class RobotNotice(Contract):
    """A robot was sent a new path."""

    kind: Literal["robot"] = "robot"
    robot: RobotRecord


ROBOT_STATES = ("driving", "arrived", "idle", "stopped")
RobotState = Literal["driving", "arrived", "idle", "stopped"]
MAX_SPEED_MPS = 100.0  # a robot reporting more is broken, not fast


class RobotStatus(Contract):
    """Where a robot is and what it drives, as the robot reports it (``robots/<robot_id>/status``).

    ``state``: driving (along the path ``seq``), arrived (at its end), idle (no path yet) or
    stopped (told to stop: it stands where it was). The path fields are all set (driving,
    arrived; stopped after a stop message) or all none (idle); the pose is none only while idle
    and nothing is known of where the robot is.
    """

    robot_id: Id
    state: RobotState
    seq: Annotated[int, Field(ge=0, le=2**53)] | None = Field(
        default=None, description="the RobotPathMsg.seq it drives (or last drove); none: none yet"
    )
    spec_id: Id | None = Field(default=None, description="the spec of that path")
    spec_version: Version | None = Field(default=None, description="the spec version of that path")
    x: Coordinate | None = Field(default=None, description="metres, map frame")
    y: Coordinate | None = Field(default=None, description="metres, map frame")
    heading: Annotated[float, Field(ge=-math.pi, le=math.pi, allow_inf_nan=False)] | None = Field(
        default=None, description="radians, map frame, in [-pi, pi]"
    )
    speed: Annotated[float, Field(ge=0, le=MAX_SPEED_MPS, allow_inf_nan=False)] = Field(default=0.0, description="m/s")
    progress: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = Field(
        default=0.0, description="share of the path's duration driven, 0..1"
    )
    elapsed_s: Annotated[float, Field(ge=0, le=1e7, allow_inf_nan=False)] = Field(
        default=0.0, description="seconds driven along the path"
    )
    stamp: Annotated[float, Field(gt=0, le=1e11, allow_inf_nan=False)] = Field(
        description="the robot's clock when it was here: seconds since the Unix epoch"
    )

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        path = (self.seq, self.spec_id, self.spec_version)
        if any(v is not None for v in path) and any(v is None for v in path):
            raise Problem("seq", "seq, spec_id and spec_version all set or all none", path)
        pose = (self.x, self.y, self.heading)
        if any(v is not None for v in pose) and any(v is None for v in pose):
            raise Problem("x", "x, y and heading all set or all none", pose)
        if self.state == "idle" and self.seq is not None:
            raise Problem("state", "driving, arrived or stopped for a robot with a path", self.state)
        if self.state in ("driving", "arrived") and (self.seq is None or self.x is None):
            raise Problem("state", f"a path (seq) and a pose (x, y, heading) when {self.state}", self.state)
        return self


__all__ = [  # RobotPathMsg lives in common (spec_store stores it) and is found here too
    "RobotCurrent",
    "RobotCurrentReply",
    "RobotNotice",
    "RobotPathMsg",
    "RobotStatus",
    "SessionNotice",
    "SpecAnnouncement",
]
