"""A session holds the robots it names until it is accepted or closed, and both ends survive a restart.

In-memory ports on thesis Fig. 4.3 (tests/thesis_example.py): the robot sink records every path
and every order to stop it is given.
"""

from __future__ import annotations

from typing import Any

import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.learner import CorrectionMsg, SessionCreate
from shared.contracts.store import AssignmentMsg
from shared.errors import Conflict, Forbidden
from shared.planning.task import Pose, Task
from shared.sessions.lifecycle import check_assignments
from shared.sessions.memory import World
from tests.thesis_example import TASK, G, S, example_session_planner

NOW = "2025-03-04T05:06:07.089+00:00"
BACK = Task("g->s", Pose(G, 0), Pose(S, 0))


@pytest.fixture
def world() -> World:
    w = World(now=lambda: NOW)
    w.add("fig", example_session_planner())
    return w


def req(sid: str = "s1", robots: dict[str, list[str]] | None = None, **changes: Any) -> SessionCreate:
    base: dict[str, Any] = {
        "session_id": sid,
        "spec_id": "fig",
        "tasks": [TaskMsg.of(TASK), TaskMsg.of(BACK)],
        "robots": {TASK.task_id: ["r1"]} if robots is None else robots,
        "strategy": "deterministic",
        "budget": 4,
        "publish": "at once",
    }
    return SessionCreate(**{**base, **changes})


def test_a_robot_another_session_holds_is_refused_naming_the_field_and_the_session(world: World) -> None:
    svc = world.service()
    svc.create(req())
    sent, events = len(world.out.paths), {k: list(v) for k, v in world.log.logs.items()}
    with pytest.raises(Conflict) as err:
        svc.create(req("s2", robots={BACK.task_id: ["r3", "r1"]}))
    assert err.value.field == "robots.g->s[1]"
    assert "robot r1 is held by session s1 (task s->g)" in err.value.message
    assert world.log.logs == events and len(world.out.paths) == sent  # nothing logged, nothing sent
    assert [s.session_id for s in svc.sessions()] == ["s1"]


def test_a_done_session_holds_its_robots_until_it_is_accepted(world: World) -> None:
    svc = world.service()
    view = svc.create(req(budget=1))
    assert view.state == "open" and view.accepted is None and view.closure is None
    done = svc.answer("s1", 1, "b")
    assert done.done and done.state == "done"  # its paths are on r1 until the accept sends the accepted ones
    with pytest.raises(Conflict, match="held by session s1"):
        svc.create(req("s2"))
    version = svc.accept("s1", "ann")
    accepted = svc.status("s1")
    assert accepted.state == "accepted" and accepted.accepted is not None
    assert accepted.accepted.model_dump() == {"version": version.version, "by": "ann", "at": version.created_at}
    assert [s.state for s in svc.sessions()] == ["accepted"] and svc.sessions()[0].accepted_version == 2
    assert svc.create(req("s2")).robots == {TASK.task_id: ["r1"]}  # released: another session may name it


def test_accepting_an_open_session_ends_it_and_it_takes_no_more_answers(world: World) -> None:
    svc = world.service()
    svc.create(req())
    svc.answer("s1", 1, "b")
    sent = len(world.out.paths)
    svc.accept("s1", "ann", iteration=1)
    assert [p[3] for p in world.out.paths[sent:]] == ["accepted session s1"]  # r1 got the previewed path
    view = svc.status("s1")
    assert view.state == "accepted" and view.done and view.pending is None
    assert view.ended_because == "accepted as fig version 2 by ann"
    for act in (
        lambda: svc.answer("s1", 2, "a"),
        lambda: svc.feedback.correct("s1", 2, CorrectionMsg(via=[[2.0, 0.0]])),
        lambda: svc.feedback.modify("s1", 2, "ann"),
    ):
        with pytest.raises(Conflict, match=r"session s1 is accepted \(accepted as fig version 2 by ann at "):
            act()
    with pytest.raises(Conflict, match="session s1 was accepted already: fig version 2"):
        svc.accept("s1", "ann")
    with pytest.raises(Conflict, match=r"is accepted .* it can no longer be closed"):
        svc.close("s1", "bob", "fleet-manager")
    assert svc.answer("s1", 1, "b").iteration == 1  # a retry of an answer given before is still acknowledged
    assert [k for k, _ in world.log.read("s1")][-3:] == ["accepted", "released", "settled"]
    assert len(world.out.paths) == sent + 1


def test_closing_stops_a_robot_without_a_fleet_task_and_takes_no_more_answers(world: World) -> None:
    svc = world.service()
    svc.create(req())
    view = svc.close("s1", "bob", "fleet-manager", "the tasks were wrong")
    assert view.state == "closed" and view.done and view.pending is None
    assert view.closure is not None and view.closure.model_dump() == {
        "by": "bob",
        "at": NOW,
        "reason": "the tasks were wrong",
    }
    assert view.ended_because == "closed by bob: the tasks were wrong"
    assert world.out.stops == [("r1", 1, "session s1 was closed by bob: no task in the fleet")]
    assert world.out.notices[-1].what == "closed" and world.out.notices[-1].view == view
    with pytest.raises(Conflict, match=r"session s1 is closed \(closed by bob at .*: the tasks were wrong\)"):
        svc.answer("s1", 1, "a")
    with pytest.raises(Conflict, match="a closed session cannot be accepted"):
        svc.accept("s1", "ann")
    with pytest.raises(Conflict, match="a closed session cannot be accepted"):
        svc.preview("s1")
    events = len(world.log.read("s1"))
    again = svc.close("s1", "carl", "fleet-manager", "twice")  # a retry: the first closure stands
    assert again.closure == view.closure and len(world.log.read("s1")) == events
    assert svc.create(req("s2")).state == "open"  # r1 is free


def test_a_closed_sessions_robot_goes_back_to_its_fleet_task(world: World) -> None:
    world.specs.fleet = [AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(TASK))]
    svc = world.service()
    first = svc.create(req())
    assert first.pending is not None
    svc.answer("s1", 1, "b")  # r1 drives the path the operator preferred, never accepted
    assert world.out.paths[-1][2].travel_time == first.pending.b.travel_time < 8.0
    svc.close("s1", "bob", "admin")
    robot, version, path, reason = world.out.paths[-1]
    assert (robot, version, reason) == ("r1", 1, "session s1 was closed by bob: back to its fleet task")
    assert path.travel_time == 8.0  # its fleet task under the spec's (written) weights: every rule obeyed
    assert world.out.stops == []


@pytest.mark.parametrize(
    ("role", "robots", "allowed"),
    [
        ("viewer", {}, False),
        ("operator", {TASK.task_id: ["r1"]}, False),  # closing moves robots: fleet.assign
        ("operator", {}, True),
        ("fleet-manager", {TASK.task_id: ["r1"]}, True),
    ],
)
def test_closing_takes_the_role_to_close_and_to_move_the_robots(
    world: World, role: str, robots: dict[str, list[str]], allowed: bool
) -> None:
    svc = world.service()
    svc.create(req(robots=robots))
    events = len(world.log.read("s1"))
    if allowed:
        assert svc.close("s1", "someone", role).state == "closed"
        return
    with pytest.raises(Forbidden):
        svc.close("s1", "someone", role)
    assert svc.status("s1").state == "open" and len(world.log.read("s1")) == events and world.out.stops == []


def test_both_ends_survive_a_restart_and_hold_no_robots(world: World) -> None:
    svc = world.service()
    svc.create(req())
    svc.create(req("s2", robots={BACK.task_id: ["r2"]}))
    svc.answer("s2", 1, "b")
    closed = svc.close("s1", "bob", "fleet-manager", "wrong")
    svc.accept("s2", "ann")
    accepted = svc.status("s2")
    again = world.service()
    assert again.replay() == 2
    assert again.status("s1").closure == closed.closure and again.status("s1").state == "closed"
    assert again.status("s2").accepted == accepted.accepted and again.status("s2").state == "accepted"
    assert again.lifecycle.held() == {}
    with pytest.raises(Conflict, match="is closed"):
        again.answer("s1", 1, "a")
    both = again.create(req("s3", robots={TASK.task_id: ["r1"], BACK.task_id: ["r2"]}))
    assert both.state == "open"


def test_an_accept_written_before_accepts_were_logged_is_found_on_replay(world: World) -> None:
    svc = world.service()
    svc.create(req())
    svc.accept("s1", "ann")
    old = ("accepted", "released", "settled")  # a log of an older learner has none of them
    world.log.logs["s1"] = [e for e in world.log.logs["s1"] if e[1] not in old]
    again = world.service()
    again.replay()
    view = again.status("s1")
    assert view.state == "accepted" and view.accepted is not None and view.accepted.version == 2
    assert [k for k, _ in world.log.read("s1")][-1] == "accepted"  # the log says so now
    assert again.create(req("s2")).state == "open"


def test_an_accept_of_a_session_without_robots_written_before_accepts_were_logged_is_found_on_replay(
    world: World, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Only sessions naming robots were looked up: after an upgrade, one accepted by an older
    learner showed as open, took answers, and its accept was refused as accepted already."""
    svc = world.service()
    svc.create(req(robots={}))
    svc.answer("s1", 1, "a")
    svc.accept("s1", "ann")
    for sid in ("s2", "s3"):  # open sessions on the same version: one look-up for all three
        svc.create(req(sid, robots={}, spec_version=1))
    old = ("accepted", "released", "settled")
    world.log.logs["s1"] = [e for e in world.log.logs["s1"] if e[1] not in old]
    asked: list[tuple[str, int | None]] = []
    version = world.specs.version
    monkeypatch.setattr(world.specs, "version", lambda s, v=None: asked.append((s, v)) or version(s, v))
    again = world.service()
    assert again.replay() == 3
    assert asked == [("fig", 2)]  # during the replay
    view = again.status("s1")
    assert view.state == "accepted" and view.accepted is not None and view.accepted.version == 2
    assert view.ended_because is not None and view.ended_because.startswith("accepted as fig version 2")
    assert [k for k, _ in world.log.read("s1")][-2:] == ["accepted", "settled"]  # accepted, and over for good
    with pytest.raises(Conflict, match="accepted"):
        again.answer("s1", 2, "a")
    assert again.status("s2").state == again.status("s3").state == "open"


def test_a_fleet_document_puts_a_robot_a_session_holds_on_its_session_task_only(world: World) -> None:
    svc = world.service()
    svc.create(req())
    held = svc.lifecycle.held()
    same = AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(TASK))
    check_assignments([same], held)  # the task it drives for the session
    other = AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(BACK))
    with pytest.raises(Conflict) as err:
        check_assignments([same.model_copy(update={"robot_id": "r5"}), other], held)
    assert err.value.field == "assignments[1].robot_id" and "held by session s1" in err.value.message
    svc.close("s1", "bob", "fleet-manager")
    check_assignments([other], svc.lifecycle.held())  # released
