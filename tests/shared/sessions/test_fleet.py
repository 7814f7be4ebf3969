"""Robots drive a version's weights: learned where it learned them, written (w0) elsewhere."""

from __future__ import annotations

import numpy as np
import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.store import AssignmentMsg, FleetDoc
from shared.errors import InvalidInput
from shared.sessions.fleet import plan_assignments, version_weights
from shared.sessions.memory import World
from tests.thesis_example import TASK, example_session_planner


@pytest.fixture
def world() -> World:
    w = World()
    w.add("fig", example_session_planner())
    return w


def test_a_constraint_the_version_did_not_learn_takes_its_written_weight(world: World) -> None:
    table = world.planners["fig"].constraints().constraints
    w0 = [c.initial for c in table]
    v1 = world.specs.version("fig")
    assert np.array_equal(version_weights(v1, table), w0)  # nothing learned yet
    learned = [0.5] + [None] * (len(table) - 1)
    v = v1.model_copy(update={"weights": learned})
    assert np.array_equal(version_weights(v, table), [0.5, *w0[1:]])
    with pytest.raises(InvalidInput) as err:
        version_weights(v1.model_copy(update={"weights": [1.0] * (len(table) + 1)}), table)
    assert err.value.field == "weights"


def test_robots_plan_with_the_learned_weight_where_there_is_one(world: World) -> None:
    table = world.planners["fig"].constraints().constraints
    doc = FleetDoc(assignments=[AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(TASK))])
    v1 = world.specs.version("fig")
    [(_, obeying)] = plan_assignments(doc, v1, world)
    free = v1.model_copy(update={"weights": [0.0] + [None] * (len(table) - 1)})  # the first rule costs nothing
    [(_, breaking)] = plan_assignments(doc, free, world)
    assert obeying.phi[0] == 0 and breaking.phi[0] > 0 and breaking.travel_time < obeying.travel_time
