"""What services publish: spec announcements, robot paths, and change notices for server push."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from shared.contracts.base import Contract, Floats, Floats2
from shared.contracts.common import Id
from shared.contracts.learner import RobotRecord, SessionView


class SpecAnnouncement(Contract):
    """A new spec version was written (published by spec_store)."""

    spec_id: Id
    version: int
    map_hash: str
    author: str


class RobotPathMsg(Contract):
    """What a robot receives: the path to drive, and why it changed."""

    robot_id: Id
    spec_id: Id
    spec_version: int
    task_id: str
    times: Floats = Field(description="seconds from the start, one per pose")
    poses: Floats2 = Field(description="(n, 4): x m, y m, heading rad, speed m/s")
    reason: str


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


class RobotNotice(Contract):
    """A robot was sent a new path."""

    kind: Literal["robot"] = "robot"
    robot: RobotRecord
