import math

import numpy as np
import pytest

from shared.lattice.graph import MotionGraph
from shared.planning import InProcessPlanner, Pose, Task
from shared.planning.metrics import (
    _tree_times,
    entropy_ratio,
    global_time_ratio,
    graph_entropy,
    task_time_ratio,
)
from shared.rules.features import explicit_feature_matrix


def diamond() -> InProcessPlanner:
    """
    0 --1s--> 1 --1s--> 3      upper route 2 s, its second edge in constraint c1
    0 --2s--> 2 --2s--> 3      lower route 4 s, no constraint
    """
    graph, order = MotionGraph.from_edges(4, [0, 1, 0, 2], [1, 3, 2, 3], [1.0, 1.0, 2.0, 2.0])
    phi = np.array([[0.0], [1.0], [0.0], [0.0]])[order]
    return InProcessPlanner(graph, explicit_feature_matrix(phi, [1], graph.edge_duration))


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
