"""The feasible set's LP: the same LP is solved once, and what it returns is the caller's own."""

from __future__ import annotations

import numpy as np
import pytest

from shared.learning.feasible import FeasibleSetLP, LpInfeasible, LpOptimal


def test_a_repeated_lp_is_not_solved_again_and_its_answer_is_the_callers_to_change(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    lp = FeasibleSetLP(np.zeros(2), np.full(2, 10.0))
    solved: list[int] = []
    inner = FeasibleSetLP._solve

    def counting(self: FeasibleSetLP, c: np.ndarray, a: np.ndarray, b: np.ndarray) -> object:
        solved.append(a.shape[0])
        return inner(self, c, a, b)

    monkeypatch.setattr(FeasibleSetLP, "_solve", counting)
    a, b = np.array([[-1.0, -1.0]]), np.array([-4.0])  # w1 + w2 >= 4
    first = lp.solve(np.ones(2), a, b)
    assert isinstance(first, LpOptimal) and first.value == pytest.approx(4.0)
    first.w[:] = -1.0  # the caller's copy
    again = lp.solve(np.ones(2), a, b)
    assert isinstance(again, LpOptimal) and again.w.sum() == pytest.approx(4.0) and solved == [1]
    tighter = lp.solve(np.ones(2), np.vstack([a, [[1.0, 0.0]]]), np.array([-4.0, 1.0]))  # and w1 <= 1
    assert isinstance(tighter, LpOptimal) and tighter.w[1] >= 3.0 - 1e-9 and solved == [1, 2]
    assert isinstance(lp.solve(np.ones(2), np.array([[1.0, 1.0]]), np.array([-1.0])), LpInfeasible)
    assert isinstance(lp.solve(np.ones(2), np.array([[1.0, 1.0]]), np.array([-1.0])), LpInfeasible)
    assert solved == [1, 2, 1]
