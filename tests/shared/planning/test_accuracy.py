import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.planning import Pose, Task
from shared.planning.accuracy import alignment, path_error, relative_error, relative_reward, weight_error
from tests.shared.planning.test_metrics import diamond


def test_weight_error_is_half_one_minus_cosine() -> None:
    assert weight_error(np.array([1.0, 0.0]), np.array([2.0, 0.0])) == 0.0
    assert weight_error(np.array([1.0, 0.0]), np.array([-1.0, 0.0])) == 1.0
    assert weight_error(np.array([1.0, 0.0]), np.array([0.0, 3.0])) == pytest.approx(0.5)
    with pytest.raises(InvalidInput):
        weight_error(np.zeros(2), np.ones(2))


def test_alignment_is_the_cosine() -> None:
    assert alignment(np.array([1.0, 1.0]), np.array([2.0, 0.0])) == pytest.approx(1 / np.sqrt(2))
    assert alignment(np.array([1.0, 0.0]), np.array([-3.0, 0.0])) == -1.0


def test_the_three_error_forms_by_hand() -> None:
    """c = 3, c* = 2 (costs): ratio 3/2 - 1; rewards R = -3, R* = -2 have no ratio; R = 1, R* = 4: 1 - 1/4."""
    assert relative_error(3.0, 2.0, "ratio") == pytest.approx(0.5)
    assert relative_error(3.0, 2.0, "difference") == pytest.approx(1.0)
    assert relative_error(-1.0, -4.0, "reward-ratio") == pytest.approx(0.75)
    assert relative_error(-1.0, -4.0, "difference") == pytest.approx(3.0)
    assert relative_error(np.array([2.0, 5.0]), 2.0, "ratio").tolist() == [0.0, 1.5]


def test_an_error_that_cannot_be_computed_is_refused_naming_candidate_and_weight() -> None:
    costs = np.array([[1.0, 2.0], [-1.0, 0.5]])  # weight 1's optimum is negative
    with pytest.raises(InvalidInput, match="candidate 3 under weight 1: a positive optimal cost"):
        relative_error(
            costs, costs.min(axis=1, keepdims=True), "ratio", candidate=np.array([[3, 7]]), weight=np.array([[0], [1]])
        )
    with pytest.raises(InvalidInput, match="candidate 0 under weight w: a positive optimal reward"):
        relative_error(3.0, 2.0, "reward-ratio", weight="w")
    with pytest.raises(InvalidInput, match="no lower than the optimal cost"):
        relative_error(1.0, 2.0, "difference")  # the "optimum" is beaten: an error below 0
    assert relative_error(costs, costs.min(axis=1, keepdims=True), "difference").min() == 0.0


def test_relative_reward_of_the_peers_by_hand() -> None:
    """Rewards under w = [1, 0] (costs negated): 3, 1, -1 -> (1 - (-1)) / (3 - (-1)) = 1/2 for the second."""
    costs = -np.array([[3.0, 9.0], [1.0, 0.0], [-1.0, 5.0]])
    w = np.array([1.0, 0.0])
    assert [relative_reward(costs, i, w) for i in range(3)] == pytest.approx([1.0, 0.5, 0.0])
    with pytest.raises(InvalidInput, match="w_user"):
        relative_reward(costs, 0, np.array([0.0, 0.0]))


def test_path_error_eq_7_4_by_hand() -> None:
    p = diamond()
    task = Task("t", Pose(0, 0), Pose(3, 0))
    upper, lower = p.plan(task, [0.0]), p.plan(task, [5.0])
    assert upper.travel_time == 2 and lower.travel_time == 4
    w_user = np.array([1.0])  # upper costs 3, lower 4: upper is optimal
    assert path_error(upper, upper, w_user) == 0.0
    assert path_error(lower, upper, w_user) == pytest.approx(4 / 3 - 1)
