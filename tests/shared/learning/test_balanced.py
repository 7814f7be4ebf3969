"""The revision's tie-break: among the most conservative weights, those that share a bounded sum."""

from __future__ import annotations

import numpy as np

from shared.learning.balanced import balance, shares_cap
from shared.learning.feasible import FeasibleSetLP, LpOptimal

SIGNS = np.ones(3)  # three penalties


def solve(a: np.ndarray, b: np.ndarray, upper: float = 10.0) -> tuple[FeasibleSetLP, np.ndarray, np.ndarray]:
    lp = FeasibleSetLP(np.zeros(3), np.full(3, upper))
    objective = -SIGNS / lp.scale
    r = lp.solve(objective, a, b)
    assert isinstance(r, LpOptimal)
    return lp, objective, balance(lp, objective, a, b, optimum=r.w, cap=shares_cap(lp, SIGNS, a, b, np.ones(3, bool)))


def test_an_answer_that_bounds_a_sum_shares_it_where_the_vertex_puts_it_on_one_rule() -> None:
    a = np.array([[1.0, 1.0, 1.0], [-1.0, -1.0, -1.0]])  # "about the same": w1 + w2 + w3 = 6 s
    b = np.array([6.0, -6.0])
    lp, objective, w = solve(a, b)
    vertex = lp.solve(objective, a, b)
    assert isinstance(vertex, LpOptimal) and int((vertex.w < 1e-6).sum()) == 2  # what the LP alone writes
    np.testing.assert_allclose(w, [2.0, 2.0, 2.0], atol=1e-5)
    assert float(objective @ w) <= vertex.value + 1e-6  # still the most conservative


def test_shares_are_fractions_of_what_each_rule_may_have_and_a_free_rule_stays_at_its_bound() -> None:
    a = np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # w1 + w2 <= 6, w1 <= 1; w3 untouched by any row
    b = np.array([6.0, 1.0])
    _, _, w = solve(a, b)
    np.testing.assert_allclose(w, [6 / 7, 36 / 7, 10.0], atol=1e-5)  # w1 >= t, w2 >= 6 t, t + 6 t = 6


def test_a_rule_the_answers_hold_at_zero_takes_no_share_and_the_others_still_split() -> None:
    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]])  # w1 <= 0; w2 + w3 <= 4
    b = np.array([0.0, 4.0])
    _, _, w = solve(a, b)
    np.testing.assert_allclose(w, [0.0, 2.0, 2.0], atol=1e-5)  # w1 has no share to give (m_1 = 0)
