"""Session report on the thesis Fig. 4.3 graph (drawn in tests/thesis_example.py).

After the operator preferred P1 (s,2,5,8,g: 4 s, breaks c1 and c2) over the written spec's path,
weights 0 reproduce P1: time ratio and entropy ratio become exactly 1 (nothing costs more
than time), the task's path changed, and the task counts as converged.
"""

import numpy as np
import pytest

from shared.sessions.report import session_report
from tests.shared.learning.test_session import started
from tests.thesis_example import TASK, example_session_planner


def test_weights_zero_reproduce_the_fastest_path() -> None:
    planner = example_session_planner()
    state, _ = started()
    report = session_report(state, planner, np.zeros(2))
    w0 = planner.planner.features.initial_weights()
    before = planner.planner.plan(TASK, w0)
    assert report.time_ratio.after == pytest.approx(1.0)
    assert report.time_ratio.before == pytest.approx(before.travel_time / 4.0)
    assert report.entropy_ratio.after == pytest.approx(1.0)
    assert report.entropy_ratio.before != pytest.approx(1.0)
    [task] = report.tasks
    assert task.after.travel_time == pytest.approx(4.0)
    assert sorted(task.after.violations) == [c.label for c in planner.planner.features.constraints]
    assert task.changed is (before.travel_time != pytest.approx(4.0))
    assert report.tasks_converged == 1


def test_weights_of_the_written_spec_change_nothing() -> None:
    planner = example_session_planner()
    state, _ = started()
    report = session_report(state, planner, planner.planner.features.initial_weights())
    assert report.time_ratio.after == report.time_ratio.before
    assert report.tasks[0].changed is False
    assert report.tasks_converged == 0  # the approved path (P1) is not what these weights pick
