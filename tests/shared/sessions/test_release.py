"""A session's release is durable and never moves a robot that something else moved since, and
nothing but its session sends a held robot a path (a new version, another session's accept).

In-memory ports on thesis Fig. 4.3 (tests/thesis_example.py). A learner killed right after logging
an event is an event log that stores the event and then raises :class:`Killed`.
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.store import AssignmentMsg, FleetDoc
from shared.sessions.fleet import replan_assignments
from shared.sessions.memory import MemoryLog, World
from tests.shared.sessions.test_lifecycle import BACK, NOW, req
from tests.thesis_example import TASK, example_session_planner


class Killed(BaseException):
    """The learner process died (SIGKILL): nothing after this point ran."""


@dataclass
class DyingLog(MemoryLog):
    """A log whose learner is killed right after it stores an event of kind ``after``."""

    after: str = ""

    def append(self, session_id: str, idem_key: str, kind: str, body: bytes) -> bool:
        created = super().append(session_id, idem_key, kind, body)
        if kind == self.after:
            self.after = ""  # the next learner lives
            raise Killed(kind)
        return created


@pytest.fixture
def world() -> World:
    w = World(log=DyingLog(), now=lambda: NOW)
    w.add("fig", example_session_planner())
    return w


def killed_after(world: World, kind: str, act: object) -> None:
    assert isinstance(world.log, DyingLog)
    world.log.after = kind
    with pytest.raises(Killed):
        act()  # type: ignore[operator]


def kinds(world: World, sid: str) -> list[str]:
    return [k for k, _ in world.log.read(sid)]


def test_a_close_cut_short_is_released_when_the_learner_starts_again(world: World) -> None:
    svc = world.service()
    svc.create(req())
    killed_after(world, "close", lambda: svc.close("s1", "bob", "fleet-manager", "wrong"))
    assert world.out.stops == [] and kinds(world, "s1")[-1] == "close"  # nobody holds r1, nobody released it
    again = world.service()
    again.replay()
    assert again.lifecycle.held() == {} and again.status("s1").state == "closed"
    assert again.lifecycle.resume() == 1
    assert world.out.stops == [("r1", 1, "session s1 was closed by bob: no task in the fleet")]
    assert kinds(world, "s1")[-3:] == ["close", "released", "settled"]
    third = world.service()
    third.replay()
    assert third.lifecycle.resume() == 0 and len(world.out.stops) == 1  # sent once


def test_a_release_left_unsent_leaves_a_robot_alone_that_another_session_took_since(world: World) -> None:
    svc = world.service()
    svc.create(req())
    killed_after(world, "close", lambda: svc.close("s1", "bob", "fleet-manager"))
    again = world.service()
    again.replay()
    again.create(req("s2", robots={BACK.task_id: ["r1"]}))  # r1 is free: s2 drives it now
    assert [(p[0], p[2].task_id) for p in world.out.paths] == [("r1", TASK.task_id), ("r1", BACK.task_id)]
    # a learner that starts later: s1's release is not logged, but r1 is s2's
    third = world.service()
    third.replay()
    third.lifecycle.resume()
    assert world.out.stops == [] and world.out.sent_by("r1") == "s2"
    assert kinds(world, "s1")[-2:] == ["released", "settled"]  # settled: not looked at again


def test_an_ended_session_logged_before_releases_were_sends_nothing(world: World) -> None:
    world.specs.fleet = [AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(TASK))]
    svc = world.service()
    svc.create(req())
    svc.close("s1", "bob", "fleet-manager")
    older = ("released", "settled")  # an older learner's log has neither
    world.log.logs["s1"] = [e for e in world.log.logs["s1"] if e[1] not in older]
    world.out.by.clear()  # and its robot records, which named no session
    paths, stops = len(world.out.paths), len(world.out.stops)
    again = world.service()
    again.replay()
    assert again.lifecycle.resume() == 1
    assert (len(world.out.paths), len(world.out.stops)) == (paths, stops)
    assert kinds(world, "s1")[-2:] == ["released", "settled"]


def test_an_accept_cut_short_sends_the_accepted_path_when_the_learner_starts_again(world: World) -> None:
    svc = world.service()
    first = svc.create(req())
    assert first.pending is not None
    svc.answer("s1", 1, "b")
    preferred = world.out.paths[-1]
    killed_after(world, "accepted", lambda: svc.accept("s1", "ann"))
    assert world.out.paths[-1] is preferred  # the accepted path was never sent
    again = world.service()
    again.replay()
    assert again.status("s1").state == "accepted"
    again.lifecycle.resume()
    robot, version, path, reason = world.out.paths[-1]
    assert (robot, version, reason) == ("r1", 2, "accepted session s1")
    assert path.travel_time == pytest.approx(preferred[2].travel_time)  # what the answer approved, now accepted
    assert kinds(world, "s1")[-3:] == ["accepted", "released", "settled"]


def test_a_new_version_and_another_sessions_accept_send_a_held_robot_nothing(world: World) -> None:
    world.specs.fleet = [
        AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(TASK)),
        AssignmentMsg(robot_id="r2", spec_id="fig", task=TaskMsg.of(TASK)),
    ]
    svc = world.service()
    svc.create(req("s1", robots={TASK.task_id: ["r1"]}))
    svc.create(req("s2", robots={TASK.task_id: ["r2"]}, tasks=[TaskMsg.of(TASK)]))
    with svc.lifecycle.sending() as held:
        sent = replan_assignments(
            FleetDoc(assignments=world.specs.fleet), svc.specs.version("fig"), world, world.out, held=held
        )
    assert (sent.planned, sent.paths, sent.held) == (2, [], {"r1": "s1", "r2": "s2"})
    svc.answer("s1", 1, "b")
    preview = svc.preview("s1")
    assert [r.robot_id for r in preview.robots] == ["r1"] and preview.held == {"r2": "s2"}
    before = len(world.out.paths)
    svc.accept("s1", "ann")
    assert [p[0] for p in world.out.paths[before:]] == ["r1"]  # r2 drives s2's path on
    assert world.out.sent_by("r2") == "s2" and svc.lifecycle.held().keys() == {"r2"}
