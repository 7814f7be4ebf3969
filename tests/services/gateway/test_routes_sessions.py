"""An error about one task of a request names that task's field, as the request wrote it."""

from __future__ import annotations

import pytest

from services.gateway.models import CorrectionIn, TaskIn
from services.gateway.routes_sessions import correction_msg, naming_tasks
from shared.errors import InvalidInput, PlanningError
from shared.planning.task import Pose, Task

GIVEN = [
    TaskIn.model_validate({"from": "dock-1", "to": "rack-2"}),
    TaskIn.model_validate({"start": {"x": 0.1, "y": 0.1}, "goal": {"x": 5.0, "y": 5.0}}),
]
TASKS = [Task("dock-1->rack-2", Pose(1, 1), Pose(9, 9)), Task("task-2", Pose(0.1, 0.1), Pose(5, 5))]


@pytest.mark.parametrize(
    ("task_id", "end", "field"),
    [
        ("task-2", "start", "tasks[1].start"),
        ("dock-1->rack-2", "goal", "tasks[0].to"),  # a point of interest's end is named as written
        ("dock-1->rack-2", None, "tasks[0]"),
        ("elsewhere", "start", None),  # not a task of this request: nothing to name
    ],
)
def test_the_blamed_end_of_the_task_is_named(task_id: str, end: str | None, field: str | None) -> None:
    with pytest.raises(PlanningError) as err, naming_tasks(GIVEN, TASKS, lambda i: f"tasks[{i}]"):
        raise PlanningError(f"task {task_id}: no", task_id=task_id, end=end)
    assert err.value.field == field


def test_a_planning_error_keeps_its_task_and_end_across_the_bus() -> None:
    err = PlanningError("task t: the goal is unreachable from the start", task_id="t", end="goal")
    back = PlanningError.rebuild(err.message, err.details())
    assert (back.task_id, back.end, back.field, back.message) == ("t", "goal", None, err.message)


@pytest.mark.parametrize(
    ("raised", "field"),
    [
        ("tasks[0].goal", "tasks[0].to"),  # {"from": "node-1", "to": "node-1"}: the caller wrote "to"
        ("tasks[0].start", "tasks[0].from"),
        ("tasks[1].goal", "tasks[1].goal"),  # a pose task wrote "goal"
        ("tasks", "tasks"),
    ],
)
def test_an_invalid_end_of_a_task_is_named_as_written(raised: str, field: str) -> None:
    with pytest.raises(InvalidInput) as err, naming_tasks(GIVEN, TASKS, lambda i: f"tasks[{i}]"):
        raise InvalidInput(raised, "a goal apart from the start (else nothing to ask about)")
    assert err.value.field == field
    assert err.value.message == f"{field}: expected a goal apart from the start (else nothing to ask about)"


def test_of_belongs_to_a_drawn_correction_and_is_refused_elsewhere() -> None:
    """``{"via": [...], "of": "b"}`` was accepted and ``of`` ignored: the path went through the via-points
    under path a's weights, whatever the operator meant by b."""
    with pytest.raises(InvalidInput, match=r"^correction\.of: expected of only with drawn") as err:
        correction_msg(CorrectionIn.model_validate({"via": [[1.0, 2.0]], "of": "b"}))
    assert err.value.field == "correction.of"
    assert correction_msg(CorrectionIn.model_validate({"drawn": [[1.0, 2.0], [2.0, 2.0]], "of": "b"})).of == "b"
    assert correction_msg(CorrectionIn.model_validate({"drawn": [[1.0, 2.0], [2.0, 2.0]]})).of == "a"
    assert correction_msg(CorrectionIn.model_validate({"via": [[1.0, 2.0]]})).via is not None
