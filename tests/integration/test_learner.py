"""Learning sessions on the bus: event-sourced, surviving kill -9, and robot path updates."""

from __future__ import annotations

import queue
import time
from typing import Any

import numpy as np
import pytest
import zenoh
from shapely.geometry import LineString

from shared import keys
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import decode, encode
from shared.contracts.common import TaskMsg
from shared.contracts.events import RobotCurrent, RobotPathMsg
from shared.contracts.log import AnswerEvent
from shared.errors import Conflict, InvalidInput, NotFound, PlanningError
from shared.rules.geojson import spec_to_geojson
from shared.rules.model import Rule, RuleKind, Spec
from tests.integration.conftest import SITE, Fleet, store_site


class Robots:
    """Collects path updates of every robot (the test's own subscriber; its callback never blocks)."""

    def __init__(self, session: zenoh.Session) -> None:
        self.inbox: queue.Queue[RobotPathMsg] = queue.Queue()
        self.sub = session.declare_subscriber(
            keys.robot_paths_all(SITE), lambda s: self.inbox.put(decode(s.payload.to_bytes(), RobotPathMsg))
        )

    def next(self, robot: str, timeout: float = 30.0, where: Any = None) -> RobotPathMsg:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                m = self.inbox.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                break
            if m.robot_id == robot and (where is None or where(m)):
                return m
        raise AssertionError(f"no path for {robot} within {timeout} s")


def create(fleet: Fleet, **fields: Any) -> ln.SessionView:
    return fleet.call(60)(ops.SESSION_CREATE, ln.SessionCreate(**{"role": "admin", **fields}))


def answer(fleet: Fleet, sid: str, iteration: int, choice: str) -> ln.SessionView:
    req = ln.SessionAnswer(session_id=sid, iteration=iteration, choice=choice, role="operator")  # type: ignore[arg-type]
    return fleet.call(60)(ops.SESSION_ANSWER, req)


def status(fleet: Fleet, sid: str) -> ln.SessionView:
    return fleet.call(60)(ops.SESSION_STATUS, ln.SessionStatus(session_id=sid))


def test_a_killed_learner_resumes_every_session_from_the_log(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    proc = fleet.learner()
    _, site = store_site(fleet)
    robots = Robots(fleet.session)
    tasks = site.tasks[:2]
    created = create(
        fleet,
        session_id="s1",
        spec_id="wh",
        strategy="random",
        budget=6,
        seed=3,
        publish="at once",  # an approved path reaches the robot without a confirming query
        tasks=[TaskMsg.of(t) for t in tasks],
        robots={tasks[0].task_id: ["r1"], tasks[1].task_id: ["r2"]},
    )
    assert created.iteration == 0 and created.pending is not None and created.pending.iteration == 1
    first = robots.next("r1")
    assert first.reason.startswith("session start") and first.poses.shape[1] == 4
    q1 = created.pending
    after1 = answer(fleet, "s1", 1, "b")
    assert after1.pending is not None and after1.pending.iteration == 2  # the reply carries the next query
    moved = "r1" if q1.task_index == 0 else "r2"
    update = robots.next(moved, where=lambda m: "preferred" in m.reason)
    assert update.times[-1] == pytest.approx(q1.b.travel_time)
    after2 = answer(fleet, "s1", 2, "a")
    again = answer(fleet, "s1", 2, "a")  # a retry of the same answer is acknowledged
    assert again.iteration == after2.iteration == 2
    with pytest.raises(Conflict, match="answered 'a' already"):
        answer(fleet, "s1", 2, "b")  # another answer to an answered query
    before = status(fleet, "s1")
    fleet.kill(proc, "learner")
    fleet.learner()
    after = status(fleet, "s1")
    assert after.iteration == 2 and after.pending == before.pending
    assert after.estimate == before.estimate and after.best == before.best
    assert after1.best[q1.task_index].travel_time == q1.b.travel_time
    assert answer(fleet, "s1", 3, "same").iteration == 3


def test_robots_get_a_new_path_when_a_revision_changes_their_optimum(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    _, site = store_site(fleet)
    robots = Robots(fleet.session)
    task = site.tasks[0]
    call = fleet.call(60)
    doc = st.FleetDoc(assignments=[st.AssignmentMsg(robot_id="r7", spec_id="wh", task=TaskMsg.of(task))])
    call(ops.FLEET_PUT, st.FleetPut(name="default", doc=doc))
    assert call(ops.ROBOTS_REFRESH, ln.RobotsRefresh(spec_id="wh")).robots == 1
    v1 = robots.next("r7")
    assert v1.spec_version == 1
    # Revision: forbid a corridor around the middle of the robot's current path.
    mid = v1.poses[len(v1.poses) // 2, :2]
    zone = LineString([mid - 0.8, mid + 0.8]).buffer(1.0)
    spec = Spec((*site.spec.rules, Rule("closed-area", RuleKind.AVOID_ZONE, zone)), name="rev")
    update = st.SpecUpdate(spec_id="wh", base_version=1, geojson=spec_to_geojson(spec), author="t", message="close")
    call(ops.SPEC_UPDATE, update)
    v2 = robots.next("r7", where=lambda m: m.spec_version == 2)
    assert not np.array_equal(v2.poses, v1.poses)
    assert np.min(np.hypot(*(v2.poses[:, :2] - mid).T)) > 0.5  # the new path keeps out of the closed area


def test_bad_session_requests_are_refused_and_nothing_is_logged(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    _, site = store_site(fleet)
    call = fleet.call(60)
    base: dict[str, Any] = {
        "spec_id": "wh",
        "strategy": "random",
        "budget": 3,
        "tasks": [TaskMsg.of(site.tasks[0])],
        "role": "admin",  # may name robots too: the refusals below are about the request, not the role
    }
    for bad, error, field in (
        ({**base, "strategy": "magic"}, InvalidInput, "strategy"),
        ({**base, "policy": "minSearch"}, InvalidInput, "policy"),  # random has no policy
        ({**base, "strategy": "merr", "p_hat": 0.5}, InvalidInput, "p_hat"),
        ({**base, "spec_id": "nope"}, NotFound, None),
        ({**base, "robots": {"no-such-task": ["r1"]}}, InvalidInput, "robots"),
    ):
        with pytest.raises(error) as err:
            call(ops.SESSION_CREATE, ln.SessionCreate(**bad))
        assert field is None or err.value.field == field  # type: ignore[attr-defined]
    assert call(ops.LOG_SESSIONS, st.LogSessions()).sessions == []
    call(ops.SESSION_CREATE, ln.SessionCreate(**base, session_id="ok"))
    assert call(ops.SESSION_CREATE, ln.SessionCreate(**base, session_id="ok")).session_id == "ok"  # a retry
    with pytest.raises(Conflict, match="other parameters"):
        call(ops.SESSION_CREATE, ln.SessionCreate(**{**base, "budget": 4}, session_id="ok"))
    with pytest.raises(Conflict):
        answer(fleet, "ok", 2, "a")  # a query that was never shown


def test_a_log_that_cannot_be_replayed_is_quarantined_and_the_learner_starts(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    proc = fleet.learner()
    _, site = store_site(fleet)
    create(fleet, session_id="good", spec_id="wh", strategy="random", budget=3, tasks=[TaskMsg.of(site.tasks[0])])
    poison = st.LogAppend(
        session_id="poisoned", idem_key="answer:1", kind="answer", body=encode(AnswerEvent(iteration=1, choice="a"))
    )
    fleet.call()(ops.LOG_APPEND, poison)  # an answer with no 'created' before it
    fleet.kill(proc, "learner")
    fleet.learner()
    assert status(fleet, "good").pending is not None
    with pytest.raises(NotFound):
        status(fleet, "poisoned")


def test_a_learner_killed_mid_answer_loses_no_acknowledged_answer(fleet: Fleet) -> None:
    """Three operators answer as fast as they can; the learner is killed with SIGKILL while answers
    are in flight. Every answer acknowledged before the kill is there after the restart, a retry
    of an answer in flight is accepted once, and every open session has its next query logged."""
    import threading

    fleet.spec_store()
    fleet.planner("w1")
    proc = fleet.learner()
    _, site = store_site(fleet)
    sids = [f"k{i}" for i in range(3)]
    for i, sid in enumerate(sids):
        create(
            fleet, session_id=sid, spec_id="wh", strategy="random", budget=40, seed=i, tasks=[TaskMsg.of(site.tasks[i])]
        )
    acked: dict[str, int] = dict.fromkeys(sids, 0)
    in_flight: dict[str, int | None] = dict.fromkeys(sids, None)
    several = threading.Semaphore(0)
    call = fleet.call(30)  # an answer plans its next query: seconds on a loaded machine

    def operator(sid: str) -> None:
        for it in range(1, 41):
            in_flight[sid] = it
            try:
                call(
                    ops.SESSION_ANSWER,
                    ln.SessionAnswer(session_id=sid, iteration=it, choice="ab"[it % 2], role="operator"),
                )  # type: ignore[arg-type]
            except Exception:  # the learner died under this answer
                return
            acked[sid] = it
            in_flight[sid] = None
            several.release()

    threads = [threading.Thread(target=operator, args=(s,)) for s in sids]
    for t in threads:
        t.start()
    for _ in range(6):  # some answers acknowledged, the others going on
        assert several.acquire(timeout=60)
    fleet.kill(proc, "learner")
    for t in threads:
        t.join(timeout=60)
    fleet.learner()
    for sid in sids:
        s = status(fleet, sid)
        assert s.iteration >= acked[sid], (sid, s.iteration, acked[sid])  # nothing acknowledged was lost
        retry = in_flight[sid]
        if retry is not None and not (s.done and retry > s.iteration):  # in flight: applied once, logged or not
            choice = "ab"[retry % 2]
            assert answer(fleet, sid, retry, choice).iteration == retry
            assert answer(fleet, sid, retry, choice).iteration == retry
            s = status(fleet, sid)
        log = fleet.call()(ops.LOG_READ, st.LogRead(session_id=sid)).events
        if s.done:  # the strategy ran out of new paths: the session was closed, and says why
            assert s.ended_because and log[-1].kind == "finished"
        else:
            assert s.pending is not None and s.pending.iteration == s.iteration + 1
            assert log[-1].kind == "query"  # the pending query is in the log, not only in memory
        answers = [e for e in log if e.kind == "answer"]
        assert len(answers) == s.iteration == len({e.idem_key for e in answers})


def test_robots_get_their_current_path_after_a_restart_of_learner_and_robots(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    proc = fleet.learner()
    _, site = store_site(fleet)
    robots = Robots(fleet.session)
    doc = st.FleetDoc(
        assignments=[
            st.AssignmentMsg(robot_id=f"robot-{k + 1}", spec_id="wh", task=TaskMsg.of(t))
            for k, t in enumerate(site.tasks[:2])
        ]
    )
    assert fleet.call(60)(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=doc)).robots == 2
    sent = robots.next("robot-1")
    fleet.kill(proc, "learner")
    fleet.learner()
    current = fleet.call()(ops.ROBOT_CURRENT, RobotCurrent(), subject="robot-1").path
    assert current is not None and np.array_equal(current.poses, sent.poses)  # kept in spec_store
    assert fleet.call()(ops.ROBOT_CURRENT, RobotCurrent(), subject="robot-8").path is None
    paths = fleet.call()(ops.ROBOTS_PATHS, ln.RobotPaths()).robots
    assert [r.robot_id for r in paths] == ["robot-1", "robot-2"]  # the fleet view survives too
    assert fleet.call(60)(ops.ROBOTS_REFRESH, ln.RobotsRefresh(spec_id="wh")).robots == 2
    with pytest.raises(AssertionError):
        robots.next("robot-1", timeout=2)  # an unchanged path is not sent again after the restart
    record = fleet.tmp / "robot-paths.jsonl"
    fleet.robots(2, record)  # a robots process that starts now asks for its paths
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and (not record.exists() or len(record.read_text().splitlines()) < 2):
        time.sleep(0.2)
    lines = [line for line in record.read_text().splitlines()]
    assert len(lines) == 2 and '"robot-1"' in "".join(lines) and '"robot-2"' in "".join(lines)


def test_a_fleet_document_that_cannot_be_planned_changes_nothing(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    _, site = store_site(fleet)
    good = st.AssignmentMsg(robot_id="robot-1", spec_id="wh", task=TaskMsg.of(site.tasks[0]))
    call = fleet.call(60)
    call(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=st.FleetDoc(assignments=[good])))
    row, col = np.argwhere(site.grid.cells >= 50)[0]
    blocked = site.grid.cell_center(row, col)
    bad_task = TaskMsg(
        task_id="into-a-wall",
        start=TaskMsg.of(site.tasks[1]).start.model_copy(update={"x": float(blocked[0]), "y": float(blocked[1])}),
        goal=TaskMsg.of(site.tasks[1]).goal,
    )
    bad = st.AssignmentMsg(robot_id="robot-2", spec_id="wh", task=bad_task)
    for doc in ([good, bad], [good, good.model_copy(update={"spec_id": "nope"})], [good, good]):
        with pytest.raises((PlanningError, InvalidInput, NotFound)):
            call(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=st.FleetDoc(assignments=doc)))
    assert call(ops.FLEET_GET, st.FleetGet(name="default")).doc.assignments == [good]
    assert [r.robot_id for r in call(ops.ROBOTS_PATHS, ln.RobotPaths()).robots] == ["robot-1"]


def test_a_robot_taken_off_the_fleet_document_is_told_to_stop(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    _, site = store_site(fleet)
    robots = Robots(fleet.session)
    call = fleet.call(60)
    one, two = (
        st.AssignmentMsg(robot_id=f"robot-{k + 1}", spec_id="wh", task=TaskMsg.of(t))
        for k, t in enumerate(site.tasks[:2])
    )
    call(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=st.FleetDoc(assignments=[one, two])))
    assert robots.next("robot-2").poses.shape[0] > 1
    assert call(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=st.FleetDoc(assignments=[one]))).robots == 1
    stop = robots.next("robot-2")  # it drove its old task on, and the fleet view said it did
    assert stop.poses.shape == (0, 4) and stop.times.size == 0 and stop.reason.startswith("unassigned")
    current = call(ops.ROBOT_CURRENT, RobotCurrent(), subject="robot-2").path
    assert current is not None and current.poses.size == 0  # a restarted robot is not sent its old task
    view = {r.robot_id: r for r in call(ops.ROBOTS_PATHS, ln.RobotPaths()).robots}
    assert view["robot-2"].poses == [] and view["robot-2"].reason.startswith("unassigned")
    assert view["robot-1"].task_id == site.tasks[0].task_id and len(view["robot-1"].poses) > 1
    call(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=st.FleetDoc(assignments=[one])))
    with pytest.raises(AssertionError):
        robots.next("robot-2", timeout=2)  # told once
    call(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=st.FleetDoc(assignments=[one, two])))
    assert robots.next("robot-2").poses.shape[0] > 1  # assigned again: it drives its task
