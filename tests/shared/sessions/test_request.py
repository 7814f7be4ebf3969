"""A session request checked and turned into its configuration, before anything is written."""

from __future__ import annotations

import numpy as np
import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.learner import SessionCreate
from shared.contracts.store import AssignmentMsg
from shared.errors import InvalidInput, NotFound
from shared.planning import Pose, Task
from shared.sessions.memory import World
from shared.sessions.request import session_config
from tests.thesis_example import TASK, example_session_planner


@pytest.fixture
def world() -> World:
    w = World()
    w.add("fig", example_session_planner())
    return w


def ask(world: World, **changes: object) -> SessionCreate:
    base: dict[str, object] = {"spec_id": "fig", "tasks": [TaskMsg.of(TASK)], "strategy": "deterministic"}
    return SessionCreate.model_validate({**base, **changes})


def test_the_configuration_holds_the_spec_versions_bounds_and_w0_is_its_written_weights(world: World) -> None:
    cfg, w0 = session_config(ask(world, budget=7), world.specs, world, lambda: "new-id")
    table = world.planners["fig"].constraints().constraints
    assert cfg.session_id == "new-id" and (cfg.spec_id, cfg.spec_version) == ("fig", 1)
    assert cfg.budget == 7 and cfg.tasks == (TASK,)
    assert np.array_equal(cfg.lower, [c.lower for c in table]) and np.array_equal(cfg.upper, [c.upper for c in table])
    assert np.array_equal(w0, [c.initial for c in table])
    assert cfg.edge_violation is not None and cfg.edge_violation.shape == (len(table),)


def test_a_goal_on_its_start_is_refused_naming_the_task(world: World) -> None:
    here = Task("stay", TASK.start, Pose(TASK.start.x, TASK.start.y))
    with pytest.raises(InvalidInput) as err:
        session_config(ask(world, tasks=[TaskMsg.of(TASK), TaskMsg.of(here)]), world.specs, world, lambda: "x")
    assert err.value.field == "tasks[1].goal"
    assert world.log.logs == {}


def test_an_unknown_spec_or_version_is_not_found(world: World) -> None:
    with pytest.raises(NotFound):
        session_config(ask(world, spec_id="nowhere"), world.specs, world, lambda: "x")
    with pytest.raises(NotFound):
        session_config(ask(world, spec_version=9), world.specs, world, lambda: "x")


@pytest.mark.parametrize(
    ("robots", "field"),
    [
        ({"s->g": ["r1", "r1"]}, "robots.s->g[1]"),  # twice on one task
        ({"s->g": ["r1"], "g->s": ["r2", "r1"]}, "robots.g->s[1]"),  # on two tasks: it would get both paths
    ],
)
def test_a_robot_named_twice_is_refused_naming_the_second_place(
    world: World, robots: dict[str, list[str]], field: str
) -> None:
    back = Task("g->s", TASK.goal, TASK.start)
    req = ask(world, tasks=[TaskMsg.of(TASK), TaskMsg.of(back)], robots=robots)
    with pytest.raises(InvalidInput) as err:
        session_config(req, world.specs, world, lambda: "x")
    assert err.value.field == field and "r1" in err.value.message
    ok = ask(world, tasks=[TaskMsg.of(TASK), TaskMsg.of(back)], robots={"s->g": ["r1", "r2"], "g->s": ["r3"]})
    cfg, _ = session_config(ok, world.specs, world, lambda: "x")  # several robots on one task are fine
    assert cfg.robots == {"s->g": ("r1", "r2"), "g->s": ("r3",)}


def test_a_robot_the_fleet_document_has_on_another_task_is_refused(world: World) -> None:
    back = Task("g->s", TASK.goal, TASK.start)
    tasks = [TaskMsg.of(TASK), TaskMsg.of(back)]
    world.specs.fleet = [
        AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(TASK)),  # this very task: the session's to move
        AssignmentMsg(robot_id="r2", spec_id="fig", task=TaskMsg.of(Task("t9", TASK.goal, TASK.start))),
        AssignmentMsg(robot_id="r3", spec_id="other", task=TaskMsg.of(TASK)),  # the same poses on another spec
    ]
    cfg, _ = session_config(
        ask(world, tasks=tasks, robots={"s->g": ["r1"], "g->s": ["r2", "r4"]}), world.specs, world, lambda: "x"
    )
    assert cfg.robots == {"s->g": ("r1",), "g->s": ("r2", "r4")}  # r2's fleet task is g->s's poses
    for robots, field, where in (
        ({"g->s": ["r1"]}, "robots.g->s[0]", "it drives s->g of spec fig"),  # it would get both tasks' paths
        ({"s->g": ["r4", "r3"]}, "robots.s->g[1]", "it drives s->g of spec other"),
    ):
        with pytest.raises(InvalidInput) as err:
            session_config(ask(world, tasks=tasks, robots=robots), world.specs, world, lambda: "x")
        assert err.value.field == field and where in err.value.message
    assert world.log.logs == {}
