"""Posterior updates by hand (eqs. 6.2, 7.10, 7.11, the logistic and the volume model) and the vectorized sampler."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.probabilistic.posterior import (
    accuracy_loglik,
    check_accuracy,
    logistic_loglik,
    metropolis,
    model_loglik,
    normalized,
    volume_loglik,
)
from shared.learning.probabilistic.priors import Prior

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


def test_volume_potential_of_two_weights() -> None:
    """Sadigh et al.: min(1, exp(-beta h . w)); h . w = -0.6 (consistent) and +0.6 (not), beta = 2."""
    assert np.exp(volume_loglik(H, W, 2.0)) == pytest.approx([1.0, np.exp(-1.2)])
    assert model_loglik("volume", H, W, p=0.9, beta=2.0) == pytest.approx(volume_loglik(H, W, 2.0))
    with pytest.raises(InvalidInput, match="model"):
        model_loglik("oracle", H, W, p=0.9, beta=2.0)


@pytest.mark.parametrize("kind", ["box", "ball", "sphere"])
def test_metropolis_stays_in_the_prior_and_moves_to_the_likely_half(kind: str) -> None:
    prior = Prior.named(kind, np.zeros(2), np.ones(2))
    rng = np.random.default_rng(0)
    init = prior.sample(200, rng)
    many = np.repeat(H, 20, axis=0)
    s = metropolis(lambda w: logistic_loglik(many, w, 5.0), prior, init, rng, steps=200)
    assert s.shape == (200, 2) and prior.inside(s).all()
    assert np.mean(s[:, 0] <= s[:, 1]) > 0.95


def test_metropolis_matches_importance_sampling_on_the_sphere() -> None:
    """The same posterior (5 answers, logistic, beta 4) by MH chains and by weighing prior draws."""
    prior = Prior.named("sphere", np.zeros(3), np.ones(3))
    h = np.array([[1.0, -1.0, 0.0], [0.5, 0.0, -1.0], [0.0, 1.0, -0.3], [1.0, 0.2, -0.5], [0.3, -0.8, 0.1]])
    rng = np.random.default_rng(4)
    mh = metropolis(lambda w: logistic_loglik(h, w, 4.0), prior, prior.sample(400, rng), rng, steps=300)
    draws = prior.sample(40000, rng)
    weights = normalized(logistic_loglik(h, draws, 4.0))
    assert mh.mean(axis=0) == pytest.approx(weights @ draws, abs=0.06)  # 400 samples: SE about 0.03


def test_fixed_coordinates_never_move() -> None:
    prior = Prior.box(np.array([0.0, 1.0]), np.array([1.0, 1.0]))
    rng = np.random.default_rng(1)
    s = metropolis(lambda w: np.zeros(w.shape[0]), prior, prior.sample(50, rng), rng, steps=20)
    assert (s[:, 1] == 1.0).all()


def test_assumed_accuracy_must_beat_a_coin() -> None:
    with pytest.raises(InvalidInput, match="p_hat"):
        check_accuracy(0.5)
