"""Every strategy behind one interface: no query about two equivalent candidates, the assumed models checked."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.probabilistic.candidates import Pool
from shared.learning.probabilistic.learners import STRATEGIES, Learner, LearnerConfig
from shared.learning.probabilistic.priors import Prior
from shared.learning.probabilistic.users import SimulatedUser
from tests.shared.learning.probabilistic.toy import F

TWIN = np.vstack([F, F[2] + np.array([1e-7, -1e-7])])  # candidate 3 is a near-duplicate of candidate 2


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_no_strategy_asks_about_a_near_duplicate_pair(strategy: str) -> None:
    rng = np.random.default_rng(2)
    prior = Prior.box(np.zeros(2), np.ones(2))
    pool = Pool.over(TWIN, prior.sample(300, rng), prior)
    assert pool.equivalent[2, 3] and not pool.equivalent[0, 2]
    user = SimulatedUser(np.array([0.5, 0.5]), "boltzmann", beta=5.0)  # F2 and its twin are its optimum
    for seed in range(8):
        learner = Learner(LearnerConfig(strategy, beta_hat=5.0, posterior_samples=20, mh_steps=10), rng)
        current = 2 if seed % 2 else 0
        for _ in range(6):
            pair = learner.query(pool, current, pool.weights[pool.opt == current].mean(axis=0))
            assert pair is not None
            i, j = pair
            assert not pool.equivalent[i, j], (strategy, pair)
            if user.prefers_first(pool.features[i], pool.features[j], rng):
                learner.observe(pool.features[i], pool.features[j])
            else:
                learner.observe(pool.features[j], pool.features[i])
                current = j


def test_keeping_a_path_with_a_twin_leaves_one_query() -> None:
    """Candidates F0, F2 and F2's twin, the current path F2 kept: every strategy asks (F2, F0)."""
    prior = Prior.box(np.zeros(2), np.ones(2))
    pool = Pool.over(TWIN[[0, 2, 3]], prior.sample(200, np.random.default_rng(0)), prior)
    for strategy in STRATEGIES:
        learner = Learner(LearnerConfig(strategy, keep_current=True), np.random.default_rng(0))
        assert learner.query(pool, 1, pool.weights[pool.opt == 1].mean(axis=0)) == (1, 0), strategy


def test_the_assumed_model_is_checked_per_strategy() -> None:
    assert LearnerConfig("random").user_model == "accuracy" and not LearnerConfig("random").sampled
    assert LearnerConfig("random", model="logistic").sampled
    assert LearnerConfig("mvr").user_model == "volume" and LearnerConfig("entropy").user_model == "logistic"
    assert LearnerConfig("regret", model="logistic").user_model == "logistic"
    assert LearnerConfig("merr").user_model == "accuracy" and not LearnerConfig("merr", model="logistic").sampled
    with pytest.raises(InvalidInput, match="model"):
        LearnerConfig("merr", model="volume")
    with pytest.raises(InvalidInput, match="regret_form"):
        LearnerConfig("regret", regret_form="log")
    with pytest.raises(InvalidInput, match="region_prior"):
        LearnerConfig("merr", region_prior="flat")


def test_random_with_the_logistic_model_estimates_from_posterior_samples() -> None:
    """The peers' random baseline: random pairs, the estimate the mean of logistic posterior samples."""
    prior = Prior.named("sphere", np.zeros(2), np.ones(2))
    rng = np.random.default_rng(5)
    pool = Pool.over(F, prior.sample(200, rng), prior)
    learner = Learner(LearnerConfig("random", model="logistic", beta_hat=5.0), rng)
    for _ in range(10):
        learner.observe(F[0], F[1])  # F0 = [1, 0] cheaper than F1 = [0, 1]: w1 < w2
    w, _ = learner.estimate(pool)
    assert w[1] > w[0] + 0.3 and np.allclose(np.linalg.norm(learner.samples(pool), axis=1), 1.0)
