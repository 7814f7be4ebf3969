"""The simulated operators: the deterministic one answers by eq. 4.3; the weight generators keep their ranges."""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.operators import USER_TYPES, DeterministicOperator, uniform_weights, user_type_weights
from shared.learning.state import Candidate, Query
from shared.planning.task import PlanResult


def candidate(phi: list[float], t: float) -> Candidate:
    none = np.zeros(0, dtype=np.int64)
    return Candidate(np.zeros(2), PlanResult("s->g", none, none, none, np.zeros(0), t, np.array(phi), t))


DETOUR, SHORTCUT = candidate([0, 0], 8.0), candidate([1, 1], 4.0)  # thesis Fig. 4.3's P0 and P1


@pytest.mark.parametrize(
    ("w_user", "expected"), [([3.0, 2.0], "a"), ([1.0, 1.0], "b"), ([2.0, 2.0], "same"), ([2.0, 2.0 + 1e-12], "same")]
)
def test_the_cheaper_path_under_the_hidden_weights_wins(w_user: list[float], expected: str) -> None:
    operator = DeterministicOperator(np.array(w_user))
    assert operator.answer(Query(1, 0, DETOUR, SHORTCUT)) == expected


def test_a_wider_tolerance_calls_near_costs_the_same() -> None:
    q = Query(1, 0, DETOUR, SHORTCUT)  # costs 8 and 4 + 2.1 + 2
    assert DeterministicOperator(np.array([2.1, 2.0])).answer(q) == "a"
    assert DeterministicOperator(np.array([2.1, 2.0]), tol=0.2).answer(q) == "same"


@pytest.mark.parametrize("kind", sorted(USER_TYPES))
def test_a_table_4_1_user_has_its_count_and_range_of_weights(kind: str) -> None:
    n, (lo, hi) = USER_TYPES[kind]
    w = user_type_weights(kind, 40.0, np.random.default_rng(1))
    assert w.shape == (n,)
    assert np.all(w >= lo * 40.0) and np.all(w <= hi * 40.0)
    np.testing.assert_array_equal(w, user_type_weights(kind, 40.0, np.random.default_rng(1)))


def test_uniform_weights_stay_below_lambda_w_max() -> None:
    w = uniform_weights(500, 0.25, 40.0, np.random.default_rng(2))
    assert w.shape == (500,) and w.min() >= 0.0 and w.max() <= 10.0 and w.max() > 9.0


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: user_type_weights("expert", 1.0, np.random.default_rng()), "user"),
        (lambda: uniform_weights(3, 0.0, 1.0, np.random.default_rng()), "lambda"),
        (lambda: uniform_weights(3, 1.5, 1.0, np.random.default_rng()), "lambda"),
    ],
)
def test_bad_parameters_are_refused_naming_them(call: object, field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        call()  # type: ignore[operator]
    assert err.value.field == field
