"""What services publish: spec announcements, robot paths, and change notices for server push."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from shared.contracts.base import Contract
from shared.contracts.common import Id, RobotPathMsg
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


__all__ = [  # RobotPathMsg lives in common (spec_store stores it) and is found here too
    "RobotCurrent",
    "RobotCurrentReply",
    "RobotNotice",
    "RobotPathMsg",
    "SessionNotice",
    "SpecAnnouncement",
]
