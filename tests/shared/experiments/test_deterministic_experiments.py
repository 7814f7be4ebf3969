"""The experiment runner on the thesis' Figure 4.3 graph, where every number is known."""

import numpy as np
import pytest

from shared.experiments.deterministic import carried, run_trial
from shared.planning import Pose, Task
from tests.thesis_example import G, S, example_planner


@pytest.mark.parametrize("policy", ["minSearch", "vertexSearch"])
def test_trial_on_example_3_records_errors_and_improvement(policy: str) -> None:
    task = Task("s->g", Pose(S, 0), Pose(G, 0))
    # w_max = 8; the user's weights (1, 2.5) make P2 (cost 7) optimal, P0 costs 8: Delta C = 1/8.
    trial = run_trial(example_planner(), task, np.array([0, 1]), lambda w_max: np.array([1.0, 2.5]), policy=policy)
    assert trial.error0 == pytest.approx(8 / 7 - 1)
    assert trial.errors_best[-1] == pytest.approx(0.0, abs=1e-9)
    assert trial.improvement == pytest.approx(100 * (8 - 7) / 8)
    assert trial.converged_at == len(trial.errors_best)
    assert trial.iterations_to(0.10) <= trial.converged_at
    assert trial.plans >= trial.converged_at


def test_carried_forward_after_convergence() -> None:
    assert carried([3.0, 1.0], 4, 9.0) == [3.0, 1.0, 1.0, 1.0]
    assert carried([], 2, 9.0) == [9.0, 9.0]
