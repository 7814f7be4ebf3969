"""Simulated users: the probability of each answer (eqs. 6.2, 7.5, 7.14) and seeded choices."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.probabilistic.users import SimulatedUser

CHEAP, DEAR = np.array([1.0, 0.0]), np.array([0.0, 1.0])
W = np.array([0.2, 0.8])  # costs .2 and .8


def test_answer_probabilities() -> None:
    assert SimulatedUser(W).prob_first(CHEAP, DEAR) == 1.0
    assert SimulatedUser(W, "accuracy", p=0.7).prob_first(DEAR, CHEAP) == pytest.approx(0.3)
    b = SimulatedUser(W, "boltzmann", beta=2.0)
    assert b.prob_first(CHEAP, DEAR) == pytest.approx(1 / (1 + np.exp(2.0 * (0.2 - 0.8))))
    assert b.prob_correct(DEAR, CHEAP) == pytest.approx(b.prob_first(CHEAP, DEAR))


def test_choices_follow_the_probability_and_the_seed() -> None:
    u = SimulatedUser(W, "accuracy", p=0.8)
    picks = [u.prefers_first(CHEAP, DEAR, np.random.default_rng(s)) for s in range(2000)]
    assert abs(np.mean(picks) - 0.8) < 0.03
    again = [u.prefers_first(CHEAP, DEAR, np.random.default_rng(s)) for s in range(2000)]
    assert picks == again


def test_bad_models_are_refused() -> None:
    with pytest.raises(InvalidInput, match="user"):
        SimulatedUser(W, "oracle")
    with pytest.raises(InvalidInput, match="p"):
        SimulatedUser(W, "accuracy", p=0.4)
