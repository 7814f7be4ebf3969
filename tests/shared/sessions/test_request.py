"""A session request checked and turned into its configuration, before anything is written."""

from __future__ import annotations

import numpy as np
import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.learner import SessionCreate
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
