import math

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.lattice.graph import MotionGraph
from shared.planning import InProcessPlanner, Pose, Task
from shared.planning.metrics import (
    _tree_times,
    alignment,
    entropy_ratio,
    global_time_ratio,
    graph_entropy,
    path_error,
    relative_error,
    relative_reward,
    task_time_ratio,
    weight_error,
)
from shared.rules.features import explicit_feature_matrix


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


def diamond() -> InProcessPlanner:
    """
    0 --1s--> 1 --1s--> 3      upper route 2 s, its second edge in constraint c1
    0 --2s--> 2 --2s--> 3      lower route 4 s, no constraint
    """
    graph, order = MotionGraph.from_edges(4, [0, 1, 0, 2], [1, 3, 2, 3], [1.0, 1.0, 2.0, 2.0])
    phi = np.array([[0.0], [1.0], [0.0], [0.0]])[order]
    return InProcessPlanner(graph, explicit_feature_matrix(phi, [1], graph.edge_duration))


def test_path_error_eq_7_4_by_hand() -> None:
    p = diamond()
    task = Task("t", Pose(0, 0), Pose(3, 0))
    upper, lower = p.plan(task, [0.0]), p.plan(task, [5.0])
    assert upper.travel_time == 2 and lower.travel_time == 4
    w_user = np.array([1.0])  # upper costs 3, lower 4: upper is optimal
    assert path_error(upper, upper, w_user) == 0.0
    assert path_error(lower, upper, w_user) == pytest.approx(4 / 3 - 1)


def test_time_ratios_by_hand() -> None:
    p = diamond()
    task = Task("t", Pose(0, 0), Pose(3, 0))
    assert task_time_ratio(p, [task], np.array([5.0])) == pytest.approx(4 / 2)
    assert task_time_ratio(p, [task], np.array([0.0])) == 1.0


def test_entropy_by_hand() -> None:
    """Vertex 0 has two successors with costs 1 and 2: p = (2/3, 1/3); vertices 1 and 2 one each (H = 0)."""
    p = diamond()
    expected = -(2 / 3) * math.log2(2 / 3) - (1 / 3) * math.log2(1 / 3)
    assert graph_entropy(p.graph, p.graph.edge_duration) == pytest.approx(expected)
    # Raising the penalised edge's cost does not change vertex 1's single choice: ratio stays 1.
    assert entropy_ratio(p, np.array([3.0])) == pytest.approx(1.0)


def test_tree_times_sum_edge_durations_along_predecessors() -> None:
    pred = np.array([-9999, 0, 1, 2, 1], dtype=np.int32)  # a tree 0-1-2-3 and 1-4
    step = np.array([0.0, 1.0, 2.0, 3.0, 5.0])
    dist = np.zeros(5)
    assert _tree_times(dist, pred, step).tolist() == [0.0, 1.0, 3.0, 6.0, 6.0]


def test_warehouse_ratios_are_consistent(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    f = warehouse_planner.features
    w0 = f.initial_weights()
    assert task_time_ratio(warehouse_planner, warehouse.tasks, w0) > 1.0
    rng = np.random.default_rng(0)
    assert global_time_ratio(warehouse_planner, np.zeros(f.dim), rng=rng, sources=3) == pytest.approx(1.0)
    assert global_time_ratio(warehouse_planner, w0, rng=np.random.default_rng(0), sources=3) > 1.0
    assert 0.0 < entropy_ratio(warehouse_planner, w0) < 1.0
