"""Simulated probabilistic sessions on a file set and on thesis Fig. 4.3 (tests/thesis_example.py)."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.experiments.peers import public_style_set
from shared.experiments.probabilistic import FileOracle, PlannerOracle, presampled_pool, simulate
from shared.learning.probabilistic.candidates import CandidateFile, distinct
from shared.learning.probabilistic.learners import STRATEGIES, LearnerConfig
from shared.learning.probabilistic.users import SimulatedUser
from tests.thesis_example import TASK, example_planner


def random_file(n: int = 40, d: int = 4, seed: int = 0) -> CandidateFile:
    rng = np.random.default_rng(seed)
    return CandidateFile(rng.uniform(0.1, 1.0, (n, d)), None, np.zeros(d), np.ones(d))


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_runs_and_records_each_iteration(strategy: str) -> None:
    src = random_file()
    rng = np.random.default_rng(1)
    user = SimulatedUser(rng.uniform(0, 1, 4), "boltzmann", beta=10.0)
    pool = None if strategy == "regret-incremental" else src.pool(rng, 200)
    rec = simulate(LearnerConfig(strategy, beta_hat=10.0), FileOracle(src), user, iterations=6, rng=rng, pool=pool)
    assert len(rec.path_error) == len(rec.weight_error) == len(rec.calls) == 6
    assert all(e >= -1e-12 for e in rec.path_error) and all(0 <= e <= 1 for e in rec.weight_error)
    assert all(0 <= p <= 1 for p in rec.p_correct)


def test_the_same_seed_gives_the_same_session() -> None:
    src = random_file()
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(7)
        user = SimulatedUser(np.array([0.3, 0.9, 0.1, 0.5]), "accuracy", p=0.9)
        runs.append(
            simulate(LearnerConfig("mvr"), FileOracle(src), user, iterations=5, rng=rng, pool=src.pool(rng, 100))
        )
    assert runs[0].path_error == runs[1].path_error and runs[0].weight_error == runs[1].weight_error


def test_regret_finds_the_users_path_on_fig_4_3_and_the_incremental_pool_plans_less() -> None:
    """w_user = [3, 2] (time weight 1): P1 costs 4 + 3 + 2 = 9, P2 6 + 3 = 9, the detour 8 (the optimum)."""
    planner = example_planner()
    lo, hi = np.array([0.0, 0.0, 1.0]), np.array([8.0, 8.0, 1.0])
    user = SimulatedUser(np.array([3.0, 2.0, 1.0]))
    calls = {}
    for strategy in ("regret", "regret-incremental"):
        oracle = PlannerOracle(planner, TASK, lo, hi)
        rng = np.random.default_rng(0)
        pool = presampled_pool(oracle, 100, rng) if strategy == "regret" else None
        rec = simulate(
            LearnerConfig(strategy, p_hat=0.95, per_iteration=2), oracle, user, iterations=5, rng=rng, pool=pool
        )
        assert rec.path_error[-1] == pytest.approx(0.0)
        calls[strategy] = oracle.calls
    assert calls["regret-incremental"] < calls["regret"]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_negative_rewards_give_no_negative_error_in_any_strategy(strategy: str) -> None:
    """Rewards of mixed sign, unit-sphere users: the difference form of eq. 7.4 is never below 0."""
    f, w = public_style_set(60, 3, near_duplicates=3, rng=np.random.default_rng(4), cloud=3000)
    keep = distinct(-f)
    src = CandidateFile(-f[keep], w[keep], -np.ones(3), np.ones(3), "reward", "sphere")
    rng = np.random.default_rng(3)
    user = SimulatedUser(src.prior.sample(1, rng)[0], "boltzmann", beta=5.0)
    pool = None if strategy == "regret-incremental" else src.pool(rng, 100)
    cfg = LearnerConfig(strategy, beta_hat=5.0, regret_form="difference")
    rec = simulate(cfg, FileOracle(src), user, iterations=4, rng=rng, pool=pool, error_form="difference")
    assert min(rec.path_error) >= 0 and all(0 <= r <= 1 for r in rec.relative_reward)
    assert all(-1 <= a <= 1 for a in rec.alignment)
    with pytest.raises(InvalidInput, match="positive optimal"):  # these rewards have no ratio form
        simulate(LearnerConfig("merr"), FileOracle(src), user, iterations=1, rng=rng, pool=pool, error_form="ratio")


def test_a_user_outside_the_prior_is_refused() -> None:
    src = random_file()
    user = SimulatedUser(np.array([0.5, 1.5, 0.2, 0.1]))
    with pytest.raises(InvalidInput, match=r"user\[0\]"):
        simulate(LearnerConfig("merr"), FileOracle(src), user, iterations=1, rng=np.random.default_rng(0))
