"""Robots drive a version's weights: learned where it learned them, written (w0) elsewhere."""

from __future__ import annotations

import numpy as np
import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.store import AssignmentMsg, FleetDoc
from shared.errors import InvalidInput, PlanningError
from shared.planning.task import Pose, Task
from shared.sessions.fleet import plan_assignments, replan_assignments, version_weights
from shared.sessions.memory import World
from tests.thesis_example import TASK, S, example_session_planner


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


def test_a_version_that_cannot_plan_one_task_stops_its_robots_and_moves_the_others(world: World) -> None:
    lost = Task("s->nowhere", Pose(S, 0), Pose(99, 0))  # as a version whose lattice loses a goal
    doc = FleetDoc(
        assignments=[
            AssignmentMsg(robot_id="r1", spec_id="fig", task=TaskMsg.of(TASK)),
            AssignmentMsg(robot_id="r2", spec_id="fig", task=TaskMsg.of(lost)),
            AssignmentMsg(robot_id="r3", spec_id="fig", task=TaskMsg.of(lost)),
            AssignmentMsg(robot_id="r4", spec_id="fig", task=TaskMsg.of(TASK)),
        ]
    )
    v1 = world.specs.version("fig")
    with pytest.raises(PlanningError):  # a document is refused whole ...
        plan_assignments(doc, v1, world)
    # ... but a version already written must still move every robot that it can plan
    sent = replan_assignments(doc, v1, world, world.out)
    assert (sent.planned, sent.paths, sent.stops) == (2, ["r1", "r4"], ["r2", "r3"])
    assert [(r, v, p.task_id) for r, v, p, _ in world.out.paths] == [("r1", 1, "s->g"), ("r4", 1, "s->g")]
    assert [(r, v) for r, v, _ in world.out.stops] == [("r2", 1), ("r3", 1)]
    assert all("vertex 99" in why and "spec fig version 1" in why for _, _, why in world.out.stops)
