"""Regret (eqs. 7.7, 7.12, 7.13, 10.1) of known pairs on the toy (tests/shared/learning/probabilistic/toy.py)."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.probabilistic import regret
from shared.learning.probabilistic.candidates import Pool
from tests.shared.learning.probabilistic.toy import F, W


def pool_ace() -> Pool:
    """Weights a = [.1, .9] (F0, c* .1), c = [.9, .1] (F1, c* .1), e = [.5, .5] (F2, c* .4)."""
    return Pool.build(F, W[[0, 2, 4]], np.zeros(2), np.ones(2))


def test_regret_is_the_cost_ratio_of_eq_7_7() -> None:
    rg = regret.regret_matrix(pool_ace())
    # r(a, c) = c(F0, c) / c*(c) = .9 / .1; r(e, a) = c(F2, a) / c*(a) = .4 / .1; r(a, e) = .5 / .4
    assert rg[0, 1] == pytest.approx(9.0) and rg[1, 0] == pytest.approx(9.0)
    assert rg[2, 0] == pytest.approx(4.0) and rg[0, 2] == pytest.approx(1.25)
    assert np.diag(rg) == pytest.approx(np.ones(3))


def test_probabilistic_symmetric_regret_and_its_maximizer() -> None:
    pool = pool_ace()
    uniform = np.full(3, 1 / 3)
    r = regret.probabilistic_regret(pool, uniform)
    assert r[0, 1] == pytest.approx(18.0 / 9) and r[0, 2] == pytest.approx(5.25 / 9)
    assert regret.max_regret_pair(pool, uniform) == (0, 1)
    skewed = np.array([0.1, 0.1, 0.8])  # a-c: .01 x 18 = .18; a-e: .08 x 5.25 = .42
    assert regret.probabilistic_regret(pool, skewed)[0, 2] == pytest.approx(0.42)
    assert regret.max_regret_pair(pool, skewed) in ((0, 2), (2, 0))


def test_keeping_the_current_path_eq_10_1() -> None:
    pool = pool_ace()
    post = np.array([0.2, 0.2, 0.6])
    # P = F0 found for a: against c: .2 (9 + 9) = 3.6; against e: .6 (1.25 + 4) = 3.15
    assert regret.max_regret_against(pool, post, 0, W[0], 1.0) == 1
    post = np.array([0.2, 0.1, 0.7])  # c: 1.8, e: 3.675
    assert regret.max_regret_against(pool, post, 0, W[0], 1.0) == 2


def test_the_ratio_form_refuses_costs_it_cannot_divide_naming_candidate_and_weight() -> None:
    pool = Pool.build(F - 1.0, W, np.zeros(2), np.ones(2))  # F0 - 1 = [0, -1]: negative optima
    with pytest.raises(InvalidInput, match=r"candidate \d+ under weight \d+: a positive optimal cost"):
        regret.regret_matrix(pool)


def test_the_difference_form_on_rewards_of_any_sign() -> None:
    """Rewards R = -F + 1 (some negative) of the toy: the regret of a's path under c is R*(c) - R(F0, c)."""
    pool = Pool.build(F - 1.0, W[[0, 2, 4]], np.zeros(2), np.ones(2))
    rg = regret.regret_matrix(pool, "difference")
    # c = [.9, .1]: costs of F0 - 1, F1 - 1, F2 - 1 are -.1, -.9, -.6: c* = -.9 (F1); F0 costs -.1
    assert rg[0, 1] == pytest.approx(0.8) and rg[1, 1] == 0.0 and (rg >= 0).all()
    assert regret.max_regret_pair(pool, np.full(3, 1 / 3), "difference") in ((0, 1), (1, 0))


def test_the_reward_ratio_form_of_thesis_7_4() -> None:
    """Rewards 2 - F (all positive): r = 1 - R / R*; under c = [.9, .1] R* = 2 - .1 (F1), F0 earns 2 - .9."""
    pool = Pool.build(F - 2.0, W[[0, 2, 4]], np.zeros(2), np.ones(2))
    rg = regret.regret_matrix(pool, "reward-ratio")
    assert rg[0, 1] == pytest.approx(1 - 1.1 / 1.9) and rg[1, 1] == 0.0


def test_equivalent_candidates_are_never_a_regret_pair() -> None:
    """F0 = [1, 0], F1 = [0, 1] and F0's twin [1 + 2e-7, -1e-7], optimal for a = [.1, .9] (2 w1 < w2).

    F0 is optimal for b = [.4, .6], F1 for c = [.9, .1]. With the posterior on a and b, eq. 7.12
    is largest for (a, b) (about .24 x 2 against .01 x 18 for (a, c)), but a and b's paths are
    equivalent: the query is (a, c) or (b, c).
    """
    f = np.array([[1.0, 0.0], [0.0, 1.0], [1.0 + 2e-7, -1e-7]])
    pool = Pool.build(f, np.array([[0.1, 0.9], [0.4, 0.6], [0.9, 0.1]]), np.zeros(2), np.ones(2))
    assert pool.opt.tolist() == [2, 0, 1] and pool.equivalent[0, 2]
    post = np.array([0.49, 0.49, 0.02])
    score = regret.probabilistic_regret(pool, post)
    assert score[0, 1] > score[0, 2]
    pair = regret.max_regret_pair(pool, post)
    assert pair is not None and 2 in pair
    assert regret.max_regret_against(pool, post, 2, pool.weights[0], 1.0) == 2  # from the twin: only c's path
