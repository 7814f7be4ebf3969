"""The half-spaces of eq. 4.5 on thesis Example 3 (tests/thesis_example.py, Fig. 4.3).

P0 is the detour (8 s, no rule broken), P1 breaks both rules in 4 s, P2 breaks c1 in 6 s.
Preferring P1 over P0 teaches ``w1 + w2 <= 4``; preferring P2 over P1 teaches ``w2 >= 2``.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.feedback import choice_rows, correction_rows, indifference, preference
from shared.planning.task import PlanResult

EPS = 1e-3


def path(phi: list[float], t: float) -> PlanResult:
    none = np.zeros(0, dtype=np.int64)
    return PlanResult("s->g", none, none, none, np.zeros(0), t, np.array(phi), t)


P0, P1, P2 = path([0, 0], 8.0), path([1, 1], 4.0), path([1, 0], 6.0)


def test_preferring_the_shortcut_bounds_the_sum_of_its_rules() -> None:
    rows = preference(P1.phi, P1.travel_time, P0.phi, P0.travel_time, EPS)
    np.testing.assert_array_equal(rows.a, [[1.0, 1.0]])
    np.testing.assert_allclose(rows.b, [4.0 - EPS])
    assert rows.contains([1.0, 2.0]) and not rows.contains([3.0, 2.0])


def test_preferring_p2_over_p1_bounds_w2_from_below() -> None:
    rows = choice_rows(P1, P2, "b", EPS)  # a = P1, b = P2 chosen
    np.testing.assert_array_equal(rows.a, [[0.0, -1.0]])
    np.testing.assert_allclose(rows.b, [-2.0 - EPS])
    assert rows.contains([0.0, 2.5]) and not rows.contains([5.0, 1.9])
    same = choice_rows(P2, P1, "a", EPS)
    np.testing.assert_array_equal(same.a, rows.a)
    np.testing.assert_array_equal(same.b, rows.b)


def test_about_the_same_pins_the_weights_to_the_hyperplane() -> None:
    rows = choice_rows(P1, P0, "same", EPS)
    assert rows.b.size == 2
    assert rows.contains([2.0, 2.0])  # 4 + 2 + 2 = 8: equal costs
    assert not rows.contains([2.0, 2.1]) and not rows.contains([2.0, 1.9])
    np.testing.assert_array_equal(rows.a, indifference(P1.phi, 4.0, P0.phi, 8.0).a)


def test_a_correction_is_preferred_over_every_shown_path() -> None:
    rows = correction_rows(P2, [P0, P1], EPS)
    np.testing.assert_array_equal(rows.a, [[1.0, 0.0], [0.0, -1.0]])
    np.testing.assert_allclose(rows.b, [2.0 - EPS, -2.0 - EPS])


def test_bad_input_is_refused_naming_the_field() -> None:
    with pytest.raises(InvalidInput) as err:
        preference([1.0, 0.0], 4.0, [1.0], 6.0)
    assert err.value.field == "phi"
    with pytest.raises(InvalidInput) as err:
        preference(P1.phi, 4.0, P0.phi, 8.0, eps=-1.0)
    assert err.value.field == "eps"
