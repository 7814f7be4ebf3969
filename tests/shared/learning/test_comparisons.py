"""Comparisons become the rows of eq. 4.5 or, untied, the likelihood rows of the probabilistic learners."""

from __future__ import annotations

import numpy as np

from shared.learning.comparisons import Comparison, half_spaces, preference_rows

FAST = (np.array([1.0, 1.0]), 4.0)  # thesis Fig. 4.3's P1
SLOW = (np.array([0.0, 0.0]), 8.0)  # the compliant detour
MID = (np.array([1.0, 0.0]), 6.0)  # P2


def test_half_spaces_stack_the_rows_of_each_comparison() -> None:
    items = [Comparison(*FAST, *SLOW), Comparison(*MID, *FAST, tied=True)]
    rows = half_spaces(items, dim=2, eps=0.5)  # w1 + w2 <= 8 - 4 - 0.5, and w2 = 6 - 4 exactly
    np.testing.assert_array_equal(rows.a, [[1.0, 1.0], [0.0, -1.0], [0.0, 1.0]])
    np.testing.assert_allclose(rows.b, [3.5, -2.0, 2.0])
    assert rows.contains([1.0, 2.0])
    assert not rows.contains([2.0, 2.0]) and not rows.contains([1.0, 1.5])


def test_no_comparison_gives_no_rows_of_the_right_width() -> None:
    rows = half_spaces([], dim=3, eps=0.1)
    assert rows.a.shape == (0, 3) and rows.b.shape == (0,)
    assert preference_rows([]).shape == (0, 0)


def test_preference_rows_append_the_time_and_skip_ties() -> None:
    items = [Comparison(*FAST, *SLOW), Comparison(*FAST, *SLOW, tied=True)]
    np.testing.assert_array_equal(preference_rows(items), [[1.0, 1.0, -4.0]])
    assert preference_rows(items[1:]).shape == (0, 3)
