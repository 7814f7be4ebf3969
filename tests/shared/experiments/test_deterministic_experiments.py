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


def test_multi_task_runner_on_example_3_gives_the_known_ratios() -> None:
    from shared.experiments.deterministic import run_multi_task, simulate_session
    from tests.thesis_example import TASK

    planner = example_planner()
    w_user = np.array([1.0, 2.5])
    sim = simulate_session(planner, planner.features, [TASK], w_user, budget=10, seed=0)
    assert len(sim.latencies) == sim.state.answers == 2  # P1 over P0, then P2 over P1, then nothing new
    assert sim.initial[0].travel_time == 8 and sim.state.best[0].result.travel_time == 6
    result = run_multi_task(planner, [TASK], w_user, iterations=10, rng=np.random.default_rng(0))
    assert result.improvement == pytest.approx(100 * (8 - 7) / 8)  # P0 costs the user 8, P2 costs 7
    assert result.task_time_ratio == pytest.approx((8 / 4, 6 / 4))  # w0 drives P0 (8 s), w_final drives P2 (6 s)


def test_study_users_weigh_penalties_by_the_scale_and_rewards_by_their_bound() -> None:
    from shared.experiments.deterministic import study_user
    from shared.learning.operators import USER_TYPES
    from shared.rules.features import explicit_feature_matrix

    f = explicit_feature_matrix(np.eye(3), [1, 1, -1], np.full(3, 2.0))  # two penalties, one road reward
    for kind, (_, (lo, hi)) in USER_TYPES.items():
        w = study_user(kind, f, 40.0, np.random.default_rng(0))
        assert (lo * 40 <= w[:2]).all() and (w[:2] <= hi * 40).all()
        assert hi * f.lower[2] <= w[2] <= lo * f.lower[2] < 0


def test_the_thesis_final_weight_maximizes_the_sum_over_the_feasible_set() -> None:
    """Fig. 4.3 with w_user = (1, 2.5): P1 over P0 gives w1 + w2 <= 4 - eps, P2 over P1 w2 >= 2 + eps;
    the largest sum of weights there is 4 - eps."""
    from shared.experiments.deterministic import simulate_session, thesis_final_weights
    from tests.thesis_example import TASK

    planner = example_planner()
    sim = simulate_session(planner, planner.features, [TASK], np.array([1.0, 2.5]), budget=10, seed=0)
    w = thesis_final_weights(sim.strategy, sim.state)
    assert w.sum() == pytest.approx(4.0 - 1e-6, abs=1e-9) and w[1] >= 2.0 + 1e-6 - 1e-9 and w[0] >= 0
