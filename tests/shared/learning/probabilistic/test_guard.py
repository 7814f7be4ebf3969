"""The answerability guard: pairs the learner predicts to be coin flips are dropped, with a fallback."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.experiments.peers import public_style_set
from shared.learning.probabilistic import guard, merr
from shared.learning.probabilistic.candidates import CandidateFile, Pool, distinct
from shared.learning.probabilistic.learners import Learner, LearnerConfig
from shared.learning.probabilistic.priors import Prior
from shared.learning.probabilistic.users import SimulatedUser

# costs c = phi . w; under w = (1, 0) candidate 1 is 0.01 dearer than 0, candidate 2 is 1 dearer
NEAR = np.array([[0.0, 0.0], [0.01, 0.3], [1.0, 0.0]])
PAIRS = np.array([[0, 1], [0, 2]])


def sigma(x: float) -> float:
    return 1.0 / (1.0 + np.exp(-x))


def test_predicted_accuracy_is_the_posterior_mean_of_the_likelier_answer() -> None:
    w = np.array([[1.0, 0.0], [0.0, 1.0]])
    pi = np.array([0.25, 0.75])
    got = guard.predicted_accuracy(w, pi, NEAR, PAIRS, 2.0)
    # pair (0, 1): gaps 0.01 and 0.3; pair (0, 2): gaps 1 and 0
    assert got[0] == pytest.approx(0.25 * sigma(0.02) + 0.75 * sigma(0.6))
    assert got[1] == pytest.approx(0.25 * sigma(2.0) + 0.75 * 0.5)


def test_a_pair_predicted_below_the_threshold_is_dropped_for_the_next_best() -> None:
    w, pi = np.array([[1.0, 0.0]]), np.ones(1)
    acc = guard.predicted_accuracy(w, pi, NEAR, PAIRS, 1.0)
    assert acc[0] < 0.55 < acc[1]  # (0, 1) is a coin flip for this posterior, (0, 2) is not
    scores = np.array([2.0, 1.0])  # the strategy prefers the coin flip

    def accuracy(part: np.ndarray) -> np.ndarray:
        return guard.predicted_accuracy(w, pi, NEAR, part, 1.0)

    assert guard.first_answerable(PAIRS, scores, accuracy, 0.55) == 1
    assert guard.first_answerable(PAIRS, scores, accuracy, 0.0) == 0  # guard off: the strategy's choice
    assert guard.first_answerable(PAIRS, scores, accuracy, 0.9) == 0  # every pair dropped: the best one
    assert guard.first_answerable(PAIRS, np.full(2, -np.inf), accuracy, 0.55) is None


def test_the_implied_scale_makes_a_random_question_as_accurate_as_p_hat() -> None:
    rng = np.random.default_rng(0)
    prior = Prior.box(np.zeros(2), np.ones(2))
    pool = Pool.over(rng.random((12, 2)), prior.sample(60, rng), prior)
    i, j = np.triu_indices(pool.n, k=1)
    keep = ~pool.equivalent[i, j]
    gaps = np.abs(pool.weights @ (pool.features[i[keep]] - pool.features[j[keep]]).T)
    for p_hat in (0.7, 0.9):
        beta = guard.implied_beta(pool, p_hat)
        assert np.mean(0.5 * (1 + np.tanh(0.5 * beta * gaps[gaps > 0]))) == pytest.approx(p_hat, abs=1e-6)
    assert guard.implied_beta(pool, 0.9) > guard.implied_beta(pool, 0.7)
    with pytest.raises(InvalidInput, match="min_accuracy"):
        LearnerConfig("merr", min_accuracy=1.5)


# C = (.4, .4) and its neighbour C' = (.405, .395) split the middle cone along w1 = w2 (cost gap .005 |w1 - w2|),
# A = (1, 0) and B = (0, 1) hold the outer thirds of the unit box
SPLIT = np.array([[0.4, 0.4], [0.405, 0.395], [1.0, 0.0], [0.0, 1.0]])


def test_merr_skips_its_greedy_choice_when_that_is_a_near_tie() -> None:
    """Eq. 6.10 from C asks (C, C'), which halves the box; the guard predicts a coin flip and asks the next best."""
    prior = Prior.box(np.zeros(2), np.ones(2))
    pool = Pool.over(SPLIT, prior.sample(400, np.random.default_rng(1)), prior)
    assert not pool.equivalent[0, 1]
    off = Learner(LearnerConfig("merr", p_hat=0.9, min_accuracy=0.0), np.random.default_rng(0))
    on = Learner(LearnerConfig("merr", p_hat=0.9, min_accuracy=guard.COIN_FLIP), np.random.default_rng(0))
    w0 = pool.weights[pool.opt == 0].mean(axis=0)
    pi = merr.weight_posterior(pool, on.region_posterior(pool))
    acc = guard.predicted_accuracy(
        pool.weights, pi, pool.features, np.array([[0, 1], [0, 2], [0, 3]]), on.guard_beta(pool)
    )
    assert acc[0] < 0.55 <= acc[1:].min()
    assert off.query(pool, 0, w0) == (0, 1)
    pair = on.query(pool, 0, w0)
    assert pair is not None and pair[0] == 0 and pair[1] in (2, 3)
    left = merr.expected_left(pool, on.region_posterior(pool), 0, 0.9)
    assert left[pair[1]] == left[2:].min()  # the best of the pairs left


def test_merr_never_asks_a_predicted_coin_flip_on_a_set_with_near_ties() -> None:
    """Sessions with a beta-5 Boltzmann user: every query's predicted accuracy is >= 0.55 while any pair has it."""
    f, w = public_style_set(120, 3, near_duplicates=10, rng=np.random.default_rng(3), cloud=6000)
    keep = distinct(-f)
    source = CandidateFile(-f[keep], w[keep], -np.ones(3), np.ones(3), "reward", "sphere")
    users = Prior.named("sphere", source.lower, source.upper)
    dropped = 0
    for trial in range(4):
        rng = np.random.default_rng([trial, 0])
        user = SimulatedUser(users.sample(1, rng)[0], "boltzmann", beta=5.0)
        pool = source.pool(np.random.default_rng([trial, 1]), 300)
        learner = Learner(LearnerConfig("merr", p_hat=0.9, min_accuracy=guard.COIN_FLIP), rng)
        off = LearnerConfig("merr", p_hat=0.9, min_accuracy=0.0)
        current = int(pool.opt[0])
        for _ in range(10):
            pair = learner.query(pool, current, pool.weights[pool.opt == current].mean(axis=0))
            assert pair is not None
            q = learner.region_posterior(pool)
            pi = merr.weight_posterior(pool, q)
            others = np.flatnonzero(np.isfinite(merr.expected_left(pool, q, current, 0.9)))
            pairs = np.column_stack([np.full(others.size, current), others])
            acc = guard.predicted_accuracy(pool.weights, pi, pool.features, pairs, learner.guard_beta(pool))
            asked = float(acc[others == pair[1]][0])
            assert asked >= guard.COIN_FLIP or acc.max() < guard.COIN_FLIP
            unguarded = Learner(off, rng)
            unguarded.h = learner.h
            dropped += unguarded.query(pool, current, pool.weights[pool.opt == current].mean(axis=0)) != pair
            i, j = pair
            if user.prefers_first(pool.features[i], pool.features[j], rng):
                learner.observe(pool.features[i], pool.features[j])
            else:
                learner.observe(pool.features[j], pool.features[i])
                current = j
    assert dropped > 0  # the guard did change some queries
