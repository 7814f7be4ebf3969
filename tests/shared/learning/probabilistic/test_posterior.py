"""Posterior updates by hand (eqs. 6.2, 7.10, 7.11 and the logistic model) and the vectorized sampler."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.probabilistic import baselines
from shared.learning.probabilistic.posterior import (
    accuracy_loglik,
    check_accuracy,
    logistic_loglik,
    metropolis,
    normalized,
)

H = np.array([[1.0, -1.0]])  # the path with features [1, 0] preferred over [0, 1]: w1 <= w2
W = np.array([[0.2, 0.8], [0.8, 0.2]])


def test_constant_accuracy_posterior_of_two_weights() -> None:
    assert accuracy_loglik(H, W, 0.8) == pytest.approx(np.log([0.8, 0.2]))
    assert normalized(accuracy_loglik(H, W, 0.8)) == pytest.approx([0.8, 0.2])
    two = np.vstack([H, H])  # the same answer twice: .64 vs .04
    assert normalized(accuracy_loglik(two, W, 0.8)) == pytest.approx([0.64 / 0.68, 0.04 / 0.68])


def test_logistic_posterior_of_two_weights() -> None:
    # h . w = -0.6 and +0.6; P = 1 / (1 + e^(beta h.w)) with beta = 2
    expected = np.array([1 / (1 + np.exp(-1.2)), 1 / (1 + np.exp(1.2))])
    assert np.exp(logistic_loglik(H, W, 2.0)) == pytest.approx(expected)


def test_metropolis_stays_in_the_box_and_moves_to_the_likely_half() -> None:
    lo, hi = np.zeros(2), np.ones(2)
    rng = np.random.default_rng(0)
    init = rng.uniform(lo, hi, (200, 2))
    many = np.repeat(H, 20, axis=0)
    s = metropolis(lambda w: logistic_loglik(many, w, 5.0), lo, hi, init, rng, steps=200)
    assert s.shape == (200, 2) and (s >= lo).all() and (s <= hi).all()
    assert np.mean(s[:, 0] <= s[:, 1]) > 0.95
    again = metropolis(
        lambda w: logistic_loglik(many, w, 5.0), lo, hi, init, np.random.default_rng(0).spawn(1)[0], steps=5
    )
    assert again.shape == s.shape


def test_fixed_coordinates_never_move() -> None:
    lo, hi = np.array([0.0, 1.0]), np.array([1.0, 1.0])
    rng = np.random.default_rng(1)
    s = metropolis(lambda w: np.zeros(w.shape[0]), lo, hi, rng.uniform(lo, hi, (50, 2)), rng, steps=20)
    assert (s[:, 1] == 1.0).all()


def test_assumed_accuracy_must_beat_a_coin() -> None:
    with pytest.raises(InvalidInput, match="p_hat"):
        check_accuracy(0.5)


def test_volume_removal_and_information_gain_by_hand() -> None:
    """One sample w = [.2, .8]: pair (F0, F1) has z = beta (c0 - c1) = 2 (-.6); P = 1 / (1 + e^z)."""
    f = np.array([[1.0, 0.0], [0.0, 1.0]])
    s = np.array([[0.2, 0.8]])
    pairs = np.array([[0, 1]])
    p = 1 / (1 + np.exp(-1.2))
    assert baselines.volume_removal(s, f, pairs, 2.0) == pytest.approx([min(p, 1 - p)], abs=1e-6)
    assert baselines.information_gain(s, f, pairs, 2.0) == pytest.approx([0.0], abs=1e-6)  # one sample: no gain
    s2 = np.array([[0.2, 0.8], [0.8, 0.2]])  # the two samples disagree: gain = H(1/2) - H(p)
    hp = -(p * np.log2(p) + (1 - p) * np.log2(1 - p))
    assert baselines.information_gain(s2, f, pairs, 2.0) == pytest.approx([1.0 - hp], abs=1e-5)
