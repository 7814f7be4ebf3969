"""A robot a session holds drives the session's paths and nothing else until the session releases it.

New spec versions (a fleet manager's, a session's own), a new fleet document, another session's
accept and a robot asking for its current path all leave it on its session's path, and say which
robots a session holds; the release then puts it on its fleet task under the latest version.

Real processes: a Zenoh router on loopback, spec_store on SQLite, a planner worker, the learner and
the gateway; the test records every robot path on the bus in the order it was sent.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any

import httpx
import pytest
import zenoh

from services.launcher import Proc
from services.learner.ports import CRASH_AFTER
from shared import keys
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import decode, encode
from shared.contracts.events import RobotCurrent, RobotPathMsg
from shared.errors import Unavailable
from tests.integration.conftest import SITE, Fleet, wait_for
from tests.integration.test_session_lifecycle import FM, H, ok, start


class Paths:
    """Every robot path published on the bus, in the order the test's subscriber got them."""

    def __init__(self, session: zenoh.Session) -> None:
        self.got: list[RobotPathMsg] = []
        self._changed = threading.Condition()
        self.sub = session.declare_subscriber(keys.robot_paths_all(SITE), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        m = decode(sample.payload.to_bytes(), RobotPathMsg)
        with self._changed:
            self.got.append(m)
            self._changed.notify_all()

    def mark(self) -> int:
        with self._changed:
            return len(self.got)

    def wait(self, robot: str, since: int, where: Callable[[RobotPathMsg], bool] | None = None) -> RobotPathMsg:
        """The first path sent to ``robot`` after ``since`` (that ``where`` accepts), waited for."""

        def found() -> RobotPathMsg | None:
            return next(
                (m for m in self.got[since:] if m.robot_id == robot and (where is None or where(m))),
                None,
            )

        with self._changed:
            if not self._changed.wait_for(lambda: found() is not None, timeout=60):
                raise AssertionError(f"no path for {robot} since message {since}")
            m = found()
            assert m is not None
            return m

    def to(self, robot: str, since: int, until: RobotPathMsg | None = None) -> list[RobotPathMsg]:
        """The paths sent to ``robot`` after ``since`` (and before ``until``, a message received)."""
        with self._changed:
            got = self.got[since:]
        if until is not None:
            got = got[: next(i for i, m in enumerate(got) if m is until)]
        return [m for m in got if m.robot_id == robot]


def current(fleet: Fleet, robot: str) -> RobotPathMsg | None:
    """What the learner tells ``robot`` to drive when it asks (as a restarted robot does)."""
    return fleet.call(30)(ops.ROBOT_CURRENT, RobotCurrent(), subject=robot).path  # type: ignore[no-any-return]


def save_version(c: httpx.Client, message: str) -> dict[str, Any]:
    """A fleet manager saves the latest version's rules again as a new version."""
    latest = ok(c.get("/specs/wh", headers=H["viewer"]))
    body = {"base_version": latest["version"], "geojson": latest["geojson"], "message": message}
    return ok(c.post("/specs/wh/versions", json=body, headers=H["fleet-manager"]), 201)  # type: ignore[no-any-return]


def held_by(c: httpx.Client) -> dict[str, str | None]:
    return {r["robot_id"]: r["held_by"] for r in ok(c.get("/fleet/robots", headers=H["viewer"]))["robots"]}


def test_a_held_robot_keeps_its_sessions_path_through_new_versions_and_documents(fleet: Fleet) -> None:
    c, pois, _ = start(fleet)
    paths = Paths(fleet.session)
    t0, t1 = {"from": pois[0], "to": pois[3]}, {"from": pois[1], "to": pois[4]}
    id0 = f"{pois[0]}->{pois[3]}"
    doc = {
        "assignments": [
            {"robot_id": "robot-1", "spec_id": "wh", "task": t0},  # the session will hold it
            {"robot_id": "robot-2", "spec_id": "wh", "task": t1},
        ]
    }
    at = paths.mark()
    ok(c.put("/fleet/assignments", json=doc, headers=H["fleet-manager"]))
    fleet_path = paths.wait("robot-1", at)
    body = {"spec_id": "wh", "strategy": "deterministic", "budget": 4, "publish": "at once"}
    ok(
        c.post(
            "/sessions",
            json={**body, "session_id": "a", "tasks": [t0], "robots": {id0: ["robot-1"]}},
            headers=H["fleet-manager"],
        ),
        201,
    )
    at = paths.mark()
    s = ok(c.post("/sessions/a/answers", json={"iteration": 1, "choice": "b"}, headers=H["operator"]))
    preferred = paths.wait("robot-1", at, lambda m: "preferred" in m.reason)
    assert preferred.times[-1] == pytest.approx(s["best"][0]["travel_time"]) != pytest.approx(fleet_path.times[-1])
    assert held_by(c) == {"robot-1": "a", "robot-2": None}

    # a fleet manager saves a new version: robot-2 is re-planned on it, robot-1 is not
    at = paths.mark()
    v2 = save_version(c, "the same rules again")
    moved = paths.wait("robot-2", at, lambda m: m.spec_version == v2["version"])
    assert paths.to("robot-1", at, until=moved) == []  # the fleet's robots are sent in document order
    now = current(fleet, "robot-1")
    assert now is not None and (now.spec_version, now.reason) == (1, preferred.reason)

    # a new fleet document (robot-1 on its session task, robot-2 moved): robot-1 is named, not sent
    at = paths.mark()
    doc2 = {"assignments": [doc["assignments"][0], {**doc["assignments"][1], "task": {"from": pois[2], "to": pois[5]}}]}
    put = ok(c.put("/fleet/assignments", json=doc2, headers=H["fleet-manager"]))
    assert (put["robots_updated"], put["robots_stopped"], put["robots_held"]) == (1, [], {"robot-1": "a"})
    moved = paths.wait("robot-2", at)
    assert paths.to("robot-1", at, until=moved) == []
    again = current(fleet, "robot-1")
    assert again is not None and encode(again) == encode(now)

    # released, it gets its fleet task under the latest version
    at = paths.mark()
    ok(c.post("/sessions/a/close", json={"reason": "done here"}, headers=H["fleet-manager"]))
    back = paths.wait("robot-1", at)
    assert back.reason == f"session a was closed by {FM}: back to its fleet task"
    assert back.spec_version == v2["version"] and back.times[-1] == pytest.approx(fleet_path.times[-1])
    assert held_by(c) == {"robot-1": None, "robot-2": None}


def kinds(fleet: Fleet, session_id: str) -> list[str]:
    """The kinds of the session's logged events, in order."""
    return [e.kind for e in fleet.call(30)(ops.LOG_READ, st.LogRead(session_id=session_id)).events]


def crashing_learner(fleet: Fleet, after: str) -> Proc:
    """A learner that kills itself (SIGKILL) right after it logs an event of kind ``after``."""
    return fleet.learner(env={CRASH_AFTER: after})


def test_a_release_cut_short_by_a_killed_learner_is_sent_when_it_starts_again(fleet: Fleet) -> None:
    c, pois, learner = start(fleet)
    paths = Paths(fleet.session)
    t0, t1 = {"from": pois[0], "to": pois[3]}, {"from": pois[1], "to": pois[4]}
    id0, id1 = f"{pois[0]}->{pois[3]}", f"{pois[1]}->{pois[4]}"
    at = paths.mark()
    doc = {"assignments": [{"robot_id": "robot-1", "spec_id": "wh", "task": t0}]}
    ok(c.put("/fleet/assignments", json=doc, headers=H["fleet-manager"]))
    fleet_path = paths.wait("robot-1", at)
    body = {"spec_id": "wh", "strategy": "deterministic", "publish": "at once"}
    a = {**body, "session_id": "a", "budget": 4, "tasks": [t0], "robots": {id0: ["robot-1", "robot-3"]}}
    ok(c.post("/sessions", json=a, headers=H["fleet-manager"]), 201)
    b = {**body, "session_id": "b", "budget": 1, "tasks": [t1], "robots": {id1: ["robot-4"]}}
    ok(c.post("/sessions", json=b, headers=H["fleet-manager"]), 201)
    at = paths.mark()
    ok(c.post("/sessions/a/answers", json={"iteration": 1, "choice": "b"}, headers=H["operator"]))
    preferred = paths.wait("robot-3", at, lambda m: "preferred" in m.reason)
    assert ok(c.post("/sessions/b/answers", json={"iteration": 1, "choice": "a"}, headers=H["operator"]))["done"]

    # killed right after the close is logged: nobody holds robot-1 and robot-3, nobody released them
    fleet.kill(learner, "learner")
    learner = crashing_learner(fleet, "close")
    at = paths.mark()
    close = ln.SessionClose(session_id="a", author="ann", role="fleet-manager", reason="wrong dock")
    with pytest.raises(Unavailable):
        fleet.call(10)(ops.SESSION_CLOSE, close)
    fleet.gone(learner, "learner")
    assert learner.popen.returncode == -signal.SIGKILL
    assert kinds(fleet, "a")[-1] == "close" and paths.to("robot-1", at) == paths.to("robot-3", at) == []
    stored = {p.path.robot_id: p for p in fleet.call(30)(ops.ROBOT_PATHS_GET, st.RobotPathsGet()).paths}
    assert stored["robot-3"].path.reason == preferred.reason  # what a restarted robot-3 would be told
    assert stored["robot-3"].session == "a"

    # the next learner sends the release on start (and is killed right after logging b's accept)
    learner = crashing_learner(fleet, "accepted")
    back = paths.wait("robot-1", at)
    assert back.reason == "session a was closed by ann via admin: back to its fleet task"
    assert back.times[-1] == pytest.approx(fleet_path.times[-1])
    stop = paths.wait("robot-3", at)
    assert stop.poses.shape == (0, 4) and stop.reason == "session a was closed by ann via admin: no task in the fleet"
    wait_for(lambda: kinds(fleet, "a")[-3:] == ["close", "released", "settled"], 30, "the release of a logged")
    told = current(fleet, "robot-3")
    assert told is not None and told.reason == stop.reason
    at = paths.mark()
    with pytest.raises(Unavailable):
        fleet.call(60)(ops.SESSION_ACCEPT, ln.SessionAccept(session_id="b", author="ann", role="fleet-manager"))
    fleet.gone(learner, "learner")
    assert kinds(fleet, "b")[-1] == "accepted" and paths.to("robot-4", at) == []

    # a learner that is not killed sends robot-4 the path of its task under the accepted version
    fleet.learner()
    accepted = paths.wait("robot-4", at)
    assert (accepted.reason, accepted.spec_version, accepted.task_id) == ("accepted session b", 2, id1)
    wait_for(lambda: kinds(fleet, "b")[-3:] == ["accepted", "released", "settled"], 30, "the release of b logged")
    assert kinds(fleet, "a").count("released") == 1  # a's release was not sent again
    # the killed learner missed the announcement of version 2: robot-1's fleet task is planned on it
    after_back = next(i for i, m in enumerate(paths.got) if m is back) + 1
    replanned = paths.wait("robot-1", after_back)
    assert (replanned.reason, replanned.spec_version) == ("spec wh version 2", 2)
    states = {x["session_id"]: x["state"] for x in ok(c.get("/sessions", headers=H["viewer"]))}
    assert states == {"a": "closed", "b": "accepted"}
