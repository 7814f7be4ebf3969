"""MERR under the logistic user model (:mod:`shared.learning.probabilistic.merr_logistic`)."""

import math
from pathlib import Path

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.experiments.peers import peer_strategies, public_style_set
from shared.experiments.probabilistic import FileOracle, simulate
from shared.learning.probabilistic import merr, merr_logistic
from shared.learning.probabilistic.candidates import CandidateFile, Pool, load_candidates, save_candidates
from shared.learning.probabilistic.learners import Learner, LearnerConfig
from shared.learning.probabilistic.users import HiddenWeights, SimulatedUser
from tests.shared.learning.probabilistic.toy import F, toy_pool


def sigma(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


def expected_error_by_hand(likes: list[float], q: list[float]) -> float:
    """1 - sum over the two answers of sum_n q_n^2 L_n^2 / m, written out term by term."""
    m = sum(qn * ln for qn, ln in zip(q, likes, strict=True))
    keep = sum((qn * ln) ** 2 for qn, ln in zip(q, likes, strict=True)) / m
    other = sum((qn * (1 - ln)) ** 2 for qn, ln in zip(q, likes, strict=True)) / (1 - m)
    return 1.0 - keep - other


def test_region_likelihood_is_the_boltzmann_accuracy_averaged_over_the_regions_weights() -> None:
    pool = toy_pool()  # regions: 0 = {[.1, .9], [.2, .8]}, 1 = {[.9, .1], [.8, .2]}, 2 = {[.5, .5], [.45, .55]}
    h = (F[0] - F[2])[None, :]  # F0 preferred over F2: h . w = w1 - .4
    like = merr_logistic.region_likelihood(pool, h, 5.0)[:, 0]
    by_hand = [
        (sigma(-5 * (0.1 - 0.4)) + sigma(-5 * (0.2 - 0.4))) / 2,
        (sigma(-5 * (0.9 - 0.4)) + sigma(-5 * (0.8 - 0.4))) / 2,
        (sigma(-5 * (0.5 - 0.4)) + sigma(-5 * (0.45 - 0.4))) / 2,
    ]
    assert like == pytest.approx(by_hand)
    post = merr_logistic.region_posterior(pool, h, 5.0)  # volume prior: 2 weights each, 1/3
    assert post == pytest.approx(np.array(by_hand) / sum(by_hand))


def test_expected_error_on_three_candidates_by_hand() -> None:
    pool = toy_pool()
    q = [1 / 3, 1 / 3, 1 / 3]
    # query (0, j): region n's P(F0 preferred) = mean over its weights of sigma(5 (c_j - c_0)), c_0 = w1
    like_1 = [  # c_1 - c_0 = w2 - w1
        (sigma(5 * 0.8) + sigma(5 * 0.6)) / 2,
        (sigma(-5 * 0.8) + sigma(-5 * 0.6)) / 2,
        (sigma(0.0) + sigma(5 * 0.1)) / 2,
    ]
    like_2 = [  # c_2 - c_0 = .4 - w1
        (sigma(5 * 0.3) + sigma(5 * 0.2)) / 2,
        (sigma(-5 * 0.5) + sigma(-5 * 0.4)) / 2,
        (sigma(-5 * 0.1) + sigma(-5 * 0.05)) / 2,
    ]
    err = merr_logistic.expected_error(pool, np.array(q), 0, 5.0)
    assert err[0] == np.inf
    assert err[1:] == pytest.approx([expected_error_by_hand(like_1, q), expected_error_by_hand(like_2, q)])
    assert (err[1:] < 1 - 1 / 3).all()  # both answers teach something: below the error before the query


def near_tie_pool() -> Pool:
    """F3 is F2 moved by 0.01 against 0.01: under every weight of the pool the two differ by under 0.01."""
    f = np.array([[1.0, 0.0], [0.0, 1.0], [0.4, 0.4], [0.41, 0.39]])
    w = np.array(
        [[0.1, 0.9], [0.2, 0.8], [0.9, 0.1], [0.8, 0.2], [0.55, 0.45], [0.52, 0.48], [0.45, 0.55], [0.48, 0.52]]
    )
    pool = Pool.build(f, w, np.zeros(2), np.ones(2))
    assert pool.opt.tolist() == [0, 0, 1, 1, 2, 2, 3, 3] and not pool.equivalent[2, 3]
    return pool


def test_a_near_tie_scores_below_a_clearly_separated_pair_under_the_logistic_model_only() -> None:
    pool = near_tie_pool()
    q = np.full(4, 0.25)
    # current F2: (2, 3) splits the regions 2 against 2 but by cost gaps under 0.01 (a coin flip at beta 5);
    # (2, 0) and (2, 1) put 3 regions against 1 with gaps of 0.05 to 0.5
    err = merr_logistic.expected_error(pool, q, 2, 5.0)
    assert err[3] > err[0] and err[3] > err[1]
    assert err[3] == pytest.approx(0.75, abs=2e-3)  # about 1 - sum q^2: the answer teaches nearly nothing
    left = merr.expected_left(pool, q, 2, 0.9)  # eq. 6.10 with constant accuracy prefers the near tie
    assert left[3] < left[0] and left[3] < left[1]
    assert merr.greedy_new_path(pool, q, 2, 0.9) == 3
    assert int(np.argmin(err)) in (0, 1)


def test_the_learner_uses_the_logistic_model_in_query_and_posterior() -> None:
    pool = near_tie_pool()
    logistic = Learner(LearnerConfig("merr", beta_hat=5.0, model="logistic"), np.random.default_rng(0))
    constant = Learner(LearnerConfig("merr", p_hat=0.9), np.random.default_rng(0))
    w2 = pool.weights[4]
    assert constant.query(pool, 2, w2) == (2, 3)  # the near tie
    assert logistic.query(pool, 2, w2) in ((2, 0), (2, 1))
    for learner in (logistic, constant):
        learner.observe(pool.features[0], pool.features[2])
    h = (pool.features[0] - pool.features[2])[None, :]
    assert logistic.region_posterior(pool) == pytest.approx(merr_logistic.region_posterior(pool, h, 5.0))
    assert constant.region_posterior(pool) == pytest.approx(merr.region_posterior(pool, h, 0.9))


def test_bad_scales_and_models_are_refused() -> None:
    with pytest.raises(InvalidInput):
        merr_logistic.region_likelihood(toy_pool(), np.ones((1, 2)), 0.0)
    with pytest.raises(InvalidInput):
        LearnerConfig("merr", model="volume")
    with pytest.raises(InvalidInput):
        peer_strategies(5.0, "difference", merr_model="boltzmann")


def coin_flip_share(source: CandidateFile, cfg: LearnerConfig) -> float:
    """The share of queries a Boltzmann user (beta 5) answers right with probability below 0.55."""
    users = HiddenWeights(source.prior)
    p_correct: list[float] = []
    for trial in range(8):
        user = SimulatedUser(users.draw(trial, np.random.default_rng([trial, 0])), "boltzmann", beta=5.0)
        pool = source.pool(np.random.default_rng([trial, 1]), 200)
        rec = simulate(cfg, FileOracle(source), user, iterations=8, rng=np.random.default_rng([trial, 2]), pool=pool,
                       error_form="difference")  # fmt: skip
        p_correct += rec.p_correct
    asked = np.array(p_correct)[np.isfinite(p_correct)]
    assert asked.size >= 40
    return float(np.mean(asked < 0.55))


def test_logistic_merr_asks_few_coin_flips_on_a_generated_near_tie_set(tmp_path: Path) -> None:
    """A small driving-style set (rewards, near-duplicates, many near ties), Boltzmann users at beta 5.

    On the same users MERR with the constant accuracy of eq. 6.2 asks many coin flips: the set is one
    where the user model matters.
    """
    f, w = public_style_set(60, 4, near_duplicates=5, rng=np.random.default_rng(3), cloud=3000)
    save_candidates(tmp_path / "set.npz", f, w, sense="reward", prior="sphere")
    source = load_candidates(tmp_path / "set.npz")
    assert coin_flip_share(source, LearnerConfig("merr", beta_hat=5.0, model="logistic")) < 0.10
    assert coin_flip_share(source, LearnerConfig("merr", p_hat=0.9)) > 0.10
