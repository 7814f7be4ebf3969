"""Learning sessions on the bus: event-sourced, surviving kill -9, and robot path updates."""

from __future__ import annotations

import os
import queue
import signal
import time
from typing import Any

import numpy as np
import pytest
import zenoh
from shapely.geometry import LineString

from services.bus.rpc import request
from shared import keys
from shared.rules.geojson import spec_to_geojson
from shared.rules.model import Rule, RuleKind, Spec
from shared.wire import RobotPath, task_to_wire
from tests.integration.conftest import SITE, Fleet, store_site


def learner(fleet: Fleet, op: str, body: dict[str, Any]) -> dict[str, Any]:
    return request(fleet.session, keys.learner(SITE, op), body, timeout=60)


class Robots:
    """Collects path updates of every robot (the test's own subscriber; its callback never blocks)."""

    def __init__(self, session: zenoh.Session) -> None:
        self.inbox: queue.Queue[RobotPath] = queue.Queue()
        self.sub = session.declare_subscriber(
            keys.robot_paths_all(SITE), lambda s: self.inbox.put(RobotPath.from_wire(s.payload.to_bytes()))
        )

    def next(self, robot: str, timeout: float = 30.0, where: Any = None) -> RobotPath:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                m = self.inbox.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                break
            if m.robot_id == robot and (where is None or where(m)):
                return m
        raise AssertionError(f"no path for {robot} within {timeout} s")


def test_a_killed_learner_resumes_every_session_from_the_log(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    proc = fleet.learner()
    _, site = store_site(fleet)
    robots = Robots(fleet.session)
    tasks = site.tasks[:2]
    created = learner(
        fleet,
        "session/create",
        {
            "session_id": "s1",
            "spec_id": "wh",
            "strategy": "random",
            "budget": 6,
            "seed": 3,
            "tasks": [task_to_wire(t) for t in tasks],
            "robots": {tasks[0].task_id: ["r1"], tasks[1].task_id: ["r2"]},
        },
    )
    assert created["iteration"] == 0 and created["pending"]["iteration"] == 1
    first = robots.next("r1")
    assert first.reason.startswith("session start") and first.poses.shape[1] == 4
    q1 = created["pending"]
    after1 = learner(fleet, "session/answer", {"session_id": "s1", "iteration": 1, "choice": "b"})
    moved = "r1" if q1["task_index"] == 0 else "r2"
    update = robots.next(moved, where=lambda m: "preferred" in m.reason)
    assert update.times[-1] == pytest.approx(q1["b"]["travel_time"])
    after2 = learner(fleet, "session/answer", {"session_id": "s1", "iteration": 2, "choice": "a"})
    again = learner(fleet, "session/answer", {"session_id": "s1", "iteration": 2, "choice": "a"})  # a retry
    assert again["iteration"] == after2["iteration"] == 2
    before = learner(fleet, "session/status", {"session_id": "s1"})
    os.kill(proc.popen.pid, signal.SIGKILL)
    proc.popen.wait(timeout=10)
    fleet.learner()
    after = learner(fleet, "session/status", {"session_id": "s1"})
    assert after["iteration"] == 2 and after["pending"] == before["pending"]
    assert after["estimate"] == before["estimate"] and after["best"] == before["best"]
    assert after1["best"][q1["task_index"]]["travel_time"] == q1["b"]["travel_time"]
    third = learner(fleet, "session/answer", {"session_id": "s1", "iteration": 3, "choice": "same"})
    assert third["iteration"] == 3


def test_robots_get_a_new_path_when_a_revision_changes_their_optimum(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    _, site = store_site(fleet)
    robots = Robots(fleet.session)
    task = site.tasks[0]
    request(
        fleet.session,
        keys.store(SITE, "fleet/put"),
        {"name": "default", "doc": {"assignments": [{"robot_id": "r7", "spec_id": "wh", "task": task_to_wire(task)}]}},
        timeout=10,
    )
    learner(fleet, "robots/refresh", {"spec_id": "wh"})
    v1 = robots.next("r7")
    assert v1.spec_version == 1
    # Revision: forbid a corridor around the middle of the robot's current path.
    mid = v1.poses[len(v1.poses) // 2, :2]
    zone = LineString([mid - 0.8, mid + 0.8]).buffer(1.0)
    spec = Spec((*site.spec.rules, Rule("closed-area", RuleKind.AVOID_ZONE, zone)), name="rev")
    request(
        fleet.session,
        keys.store(SITE, "spec/update"),
        {"spec_id": "wh", "base_version": 1, "geojson": spec_to_geojson(spec), "author": "t", "message": "close"},
        timeout=10,
    )
    v2 = robots.next("r7", where=lambda m: m.spec_version == 2)
    assert not np.array_equal(v2.poses, v1.poses)
    assert np.min(np.hypot(*(v2.poses[:, :2] - mid).T)) > 0.5  # the new path keeps out of the closed area


def test_bad_session_requests_are_refused_and_nothing_is_logged(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    _, site = store_site(fleet)
    from services.bus.rpc import call
    from shared.errors import Conflict
    from shared.wire import RemoteError, decode, encode

    def raw(op: str, body: dict[str, Any]) -> dict[str, Any]:
        return decode(call(fleet.session, keys.learner(SITE, op), encode(body), timeout=30))

    base = {"spec_id": "wh", "strategy": "random", "budget": 3, "tasks": [task_to_wire(site.tasks[0])]}
    for bad, field in (
        ({**base, "strategy": "magic"}, "strategy"),
        ({**base, "tasks": []}, "tasks"),
        ({**base, "budget": 0}, "budget"),
        ({**base, "spec_id": "nope"}, None),
    ):
        try:
            raw("session/create", bad)
        except RemoteError as err:
            assert field is None or err.field == field
        else:
            raise AssertionError("accepted a bad session")
    assert request(fleet.session, keys.store(SITE, "log/sessions"), {}, timeout=10)["sessions"] == []
    learner(fleet, "session/create", {**base, "session_id": "ok"})
    try:
        raw("session/answer", {"session_id": "ok", "iteration": 2, "choice": "a"})
    except RemoteError as err:
        assert err.code == Conflict.code
    else:
        raise AssertionError("answered a query that was never shown")
