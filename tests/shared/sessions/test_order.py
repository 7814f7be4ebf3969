"""A spec's fleet paths go out one send at a time and never onto an older version than one sent:
a catch-up re-plans robots on a version the learner missed, once; a release planned on an older
version never follows a re-plan on a newer one.

In-memory ports on thesis Fig. 4.3 (tests/thesis_example.py); a learner restart is a new service
on the same ports (the robot sink's records are spec_store's).
"""

from __future__ import annotations

import threading
from typing import Any

import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.store import AssignmentMsg
from shared.sessions.memory import World
from tests.shared.sessions.test_lifecycle import BACK, NOW, req
from tests.thesis_example import TASK, example_session_planner


@pytest.fixture
def world() -> World:
    w = World(now=lambda: NOW)
    w.add("fig", example_session_planner())
    w.add("alt", example_session_planner())
    return w


def assign(world: World, *pairs: tuple[str, str]) -> None:
    world.specs.fleet = [AssignmentMsg(robot_id=r, spec_id=s, task=TaskMsg.of(TASK)) for r, s in pairs]


def write_version(world: World, spec_id: str) -> int:
    """A version written while the learner is down or cut off (nobody re-plans on it)."""
    latest = world.specs.version(spec_id)
    return world.specs.revise(spec_id, latest.version, [2.0, 3.0], author="t", message="m").version


def test_a_restarted_learner_catches_up_once_in_order_on_versions_it_missed(world: World) -> None:
    assign(world, ("r1", "alt"), ("r2", "fig"), ("r3", "fig"))
    svc = world.service()
    for spec in ("fig", "alt"):
        svc.order.replan(spec)
    assert world.out.on == {"r1": ("alt", 1), "r2": ("fig", 1), "r3": ("fig", 1)}
    v_fig, v_alt = write_version(world, "fig"), write_version(world, "alt")
    again = world.service()
    again.replay()
    assert again.order.behind() == {"alt": v_alt, "fig": v_fig}  # the document's order
    before = len(world.out.paths)
    done = again.order.catch_up()
    assert [(r, v) for r, v, _, _ in world.out.paths[before:]] == [("r1", v_alt), ("r2", v_fig), ("r3", v_fig)]
    assert list(done) == ["alt", "fig"] and done["fig"].paths == ["r2", "r3"]
    assert again.order.behind() == {} and again.order.catch_up() == {}  # once
    assert len(world.out.paths) == before + 3


def test_a_catch_up_leaves_a_held_robot_alone_and_an_old_announcement_moves_no_robot_back(world: World) -> None:
    assign(world, ("r1", "fig"), ("r2", "fig"))
    svc = world.service()
    svc.order.replan("fig")
    svc.create(req("s1", robots={TASK.task_id: ["r2"]}, tasks=[TaskMsg.of(TASK), TaskMsg.of(BACK)]))
    v2 = write_version(world, "fig")
    again = world.service()
    again.replay()
    again.order.catch_up()
    assert world.out.on["r1"] == ("fig", v2) and world.out.sent_by("r2") == "s1"  # r2 drives its session's path
    third = world.service()  # restarted again: it knows what the robots drive from their records alone
    third.replay()
    assert third.order.behind() == {}  # only r2 is behind, and s1 holds it
    before = len(world.out.paths)
    sent = third.order.replan("fig", 1)  # the announcement of version 1, late
    assert (sent.paths, sent.stops, len(world.out.paths)) == ([], [], before)
    assert world.out.on["r1"] == ("fig", v2)


def test_a_release_planned_on_an_older_version_never_follows_a_replan_on_a_newer_one(
    world: World, monkeypatch: pytest.MonkeyPatch
) -> None:
    assign(world, ("r1", "fig"), ("r2", "fig"))
    svc = world.service()
    svc.order.replan("fig")
    svc.create(req("s1", robots={TASK.task_id: ["r1"]}))
    svc.answer("s1", 1, "b")  # r1 drives the session's path
    assert world.out.sent_by("r1") == "s1"
    planner = world.planners["fig"]
    plan_batch = planner.plan_batch
    armed, planning, go = [True], threading.Event(), threading.Event()

    def blocking(*args: Any, **kwargs: Any) -> Any:
        if armed[0]:  # the release's plan on version 1: hold it until the re-plan has run or waits
            armed[0] = False
            planning.set()
            assert go.wait(10), "the re-plan neither ran nor waited"
        return plan_batch(*args, **kwargs)

    monkeypatch.setattr(planner, "plan_batch", blocking)
    svc.order.waiting = lambda spec_id: go.set()  # the re-plan waits for the release: let the release go on
    closing = threading.Thread(target=svc.close, args=("s1", "bob", "admin"))
    closing.start()
    assert planning.wait(10)
    v2 = write_version(world, "fig")

    def replan() -> None:
        svc.order.replan("fig", v2)  # its announcement
        go.set()  # ran without waiting: the release would now send version 1's path after it

    replanning = threading.Thread(target=replan)
    replanning.start()
    closing.join(10)
    replanning.join(10)
    assert not closing.is_alive() and not replanning.is_alive()
    r1 = [(v, why) for r, v, _, why in world.out.paths if r == "r1"]
    assert r1[-2:] == [(1, "session s1 was closed by bob: back to its fleet task"), (v2, f"spec fig version {v2}")]
    assert world.out.on == {"r1": ("fig", v2), "r2": ("fig", v2)}
