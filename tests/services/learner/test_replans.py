"""A re-plan that no planner answered is tried again with backoff until one answers or a newer
version's re-plan supersedes it, logged once per outage and counted in a gauge meanwhile.

The learner's re-plans on the session core with in-memory ports (thesis Fig. 4.3): a planner
"down" is one whose port raises :class:`Unavailable`, as the pool does when no worker answers.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator
from typing import Any

import pytest
from prometheus_client import CollectorRegistry

from services.learner.replans import Replans
from shared.contracts.common import TaskMsg
from shared.contracts.store import AssignmentMsg
from shared.errors import Unavailable
from shared.sessions.local import LocalPlanner
from shared.sessions.memory import World
from tests.thesis_example import TASK, example_session_planner

WAITING = "prefleet_learner_replans_waiting"


@pytest.fixture
def world() -> World:
    w = World()
    w.add("fig", example_session_planner())
    w.specs.fleet = [AssignmentMsg(robot_id=r, spec_id="fig", task=TaskMsg.of(TASK)) for r in ("r1", "r2")]
    return w


@pytest.fixture
def stop() -> Iterator[threading.Event]:
    event = threading.Event()
    yield event
    event.set()  # no retry outlives its test


def new_version(world: World) -> int:
    v = world.specs.version("fig")
    return world.specs.revise("fig", v.version, [2.0, 3.0], author="t", message="m").version


def planners_down(world: World, monkeypatch: pytest.MonkeyPatch, down: Any) -> None:
    """``down(spec_version)`` True: that version's planner does not answer."""
    real = world.planner

    def planner(spec_id: str, spec_version: int, *args: Any, **kwargs: Any) -> LocalPlanner:
        if down(spec_version):
            raise Unavailable("the planner pool of site t")
        return real(spec_id, spec_version, *args, **kwargs)

    monkeypatch.setattr(world, "planner", planner)


def test_a_replan_nobody_answered_is_retried_until_a_planner_answers_and_logged_once(
    world: World, stop: threading.Event, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    svc, registry = world.service(), CollectorRegistry()
    replans = Replans(svc.order, stop, registry, first_s=0.001, cap_s=0.004)
    v2 = new_version(world)
    tries, gauge = [0], []

    def down(version: int) -> bool:
        tries[0] += 1
        gauge.append(registry.get_sample_value(WAITING))
        return tries[0] <= 5  # five tries unanswered, then the planners are back

    planners_down(world, monkeypatch, down)
    with caplog.at_level(logging.DEBUG, logger="services.learner.replans"):
        assert replans.run("fig", v2) is False
        replans.threads["fig"].join(10)
    assert tries[0] == 6 and gauge == [0, 1, 1, 1, 1, 1]  # waiting from the first failure until it went through
    assert registry.get_sample_value(WAITING) == 0 and replans.waiting == {}
    assert world.out.on == {"r1": ("fig", v2), "r2": ("fig", v2)}
    warned = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert warned == [
        f"re-planning spec fig version {v2}: the planner pool of site t is unavailable; retry in 1 s; trying again,"
        " at most 0.004 s apart, until it answers"
    ]
    assert f"re-planning spec fig version {v2} went through after 6 tries" in caplog.messages


def test_a_waiting_replan_gives_way_to_a_newer_version_sent_meanwhile(
    world: World, stop: threading.Event, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    svc = world.service()
    replans = Replans(svc.order, stop, first_s=0.001, cap_s=0.004)
    v2 = new_version(world)
    planners_down(world, monkeypatch, lambda version: version == v2)  # version 2's planner never answers
    assert replans.run("fig", v2) is False and replans.waiting == {"fig": v2}
    v3 = new_version(world)
    assert replans.run("fig", v3) is True  # its announcement
    with caplog.at_level(logging.INFO, logger="services.learner.replans"):
        replans.threads["fig"].join(10)
    assert not replans.threads["fig"].is_alive() and replans.waiting == {}
    assert f"re-planning spec fig version {v2}: superseded by version {v3}, sent meanwhile" in caplog.messages
    assert {v for _, v, _, _ in world.out.paths} == {v3}  # version 2's paths never went out
