"""A* guided by the cost-to-goal under the lowest costs the weight bounds allow (shared.planning.guide)."""

from __future__ import annotations

import numpy as np
import pytest

from shared.lattice.graph import MotionGraph
from shared.planning import InProcessPlanner
from shared.planning._dijkstra import astar_w, distances
from shared.planning.guide import GoalGuide
from shared.rules.features import explicit_feature_matrix


def astar(g, cost, h, sources, targets, *, limit=np.inf):  # type: ignore[no-untyped-def]
    """A* on precomputed edge costs: the kernel with an empty Phi."""
    empty = np.zeros(cost.shape[0] + 1, dtype=np.int64)
    none, w = np.zeros(0, dtype=np.int64), np.zeros(0)
    pred = np.empty(g.n_states, dtype=np.int64)
    return astar_w(g.indptr, g.edge_dst, cost, empty, none, w, w, h, sources, targets, pred, limit)


def _weights(planner: InProcessPlanner, rng: np.random.Generator, kind: str) -> np.ndarray:
    f = planner.features
    pen = f.signs > 0
    if kind == "bounds":  # the bounds' corner: every rule at its initial weight
        return f.initial_weights()
    if kind == "hard":  # one rule soft, every other penalty hard
        w = np.where(pen, np.inf, f.lower * rng.uniform(0, 1, f.dim))
        w[int(rng.choice(np.nonzero(pen)[0]))] = rng.uniform(0, 20)
        return w
    return np.where(pen, rng.uniform(0, 30, f.dim), f.lower * rng.uniform(0, 1, f.dim))


@pytest.mark.parametrize("kind", ["bounds", "random", "hard"])
def test_guided_plans_cost_what_dijkstra_finds(warehouse, warehouse_lattice, warehouse_features, kind) -> None:  # type: ignore[no-untyped-def]
    guided = InProcessPlanner(warehouse_lattice, warehouse_features)
    plain = InProcessPlanner(warehouse_lattice, warehouse_features, guide=False)
    rng = np.random.default_rng(11)
    built = []
    for _ in range(3):
        w = _weights(guided, rng, kind)[None, :]
        assert guided.guide.admits_weights(w[0], warehouse_features.lower)
        pairs = zip(guided.plan_batch(warehouse.tasks, w)[0], plain.plan_batch(warehouse.tasks, w)[0], strict=True)
        for a, b in pairs:
            assert a.cost == pytest.approx(b.cost, rel=1e-9, abs=1e-9)
            assert np.isfinite(a.cost)
        built.append(guided.guide.built)
    assert 1 <= built[0] <= len(warehouse.tasks) and built[-1] == built[0]  # one backward search per goal, then reused


def test_the_heuristic_is_consistent_and_exact_under_the_floor(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    g, guide = warehouse_planner.graph, warehouse_planner.guide
    targets = warehouse_planner.resolve_goal(warehouse.tasks[1])
    h = guide.heuristic(targets)
    finite = np.isfinite(h[g.edge_src]) & np.isfinite(h[g.edge_dst])
    # h(u) <= c_floor(u, v) + h(v) on every edge: so for any costs >= c_floor
    assert np.all(h[g.edge_src][finite] <= guide.floor[finite] + h[g.edge_dst][finite] + 1e-9)
    assert np.all(h[targets] == 0.0)
    # A* under the floor costs themselves reaches the goal at exactly h(start)
    src = warehouse_planner.resolve_start(warehouse.tasks[1])
    reached, cost = astar(g, guide.floor, h, src, targets)
    assert reached in set(targets.tolist()) and cost == pytest.approx(float(h[src].min()))


def test_costs_below_the_floor_are_planned_without_the_heuristic(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    f = warehouse_planner.features
    w = np.where(f.signs > 0, 0.0, f.lower)
    w[int(np.nonzero(f.signs < 0)[0][0])] *= 1.0005  # a reward just beyond its bound: h would overestimate
    assert not warehouse_planner.guide.admits_weights(w, f.lower)
    costs = warehouse_planner.edge_costs(w)
    assert not warehouse_planner.guide.admits(costs)
    plain = InProcessPlanner(warehouse_planner.graph, f, guide=False)
    for task in warehouse.tasks[:4]:
        assert warehouse_planner.plan(task, w).cost == pytest.approx(plain.plan(task, w).cost, rel=1e-12)


def test_an_unreachable_goal_and_a_tight_limit_on_a_tiny_graph() -> None:
    # 0 -> 1 -> 2 and an isolated state 3
    graph, order = MotionGraph.from_edges(4, [0, 1], [1, 2], np.array([1.0, 2.0]))
    planner = InProcessPlanner(graph, explicit_feature_matrix(np.zeros((2, 1))[order], np.ones(1), graph.edge_duration))
    g = planner.graph
    h = np.empty(4)
    rev_edge, rev_indptr = g.reverse_index
    distances(rev_indptr, rev_edge, g.edge_src, g.edge_duration, np.array([2], dtype=np.int64), h)
    assert h.tolist() == [3.0, 2.0, 0.0, np.inf]
    one = np.array([0], dtype=np.int64)
    assert astar(g, g.edge_duration, h, one, np.array([3], dtype=np.int64))[0] == -1
    assert astar(g, g.edge_duration, h, one, np.array([2], dtype=np.int64), limit=2.5)[0] == -1
    assert astar(g, g.edge_duration, h, one, np.array([2], dtype=np.int64), limit=3.0) == (2, 3.0)
    with pytest.raises(ValueError, match="out of range"):
        astar(g, g.edge_duration, h, one + 9, one)
    with pytest.raises(ValueError, match="lengths"):
        distances(rev_indptr, rev_edge, g.edge_src, g.edge_duration, one, h[:2])


def test_the_guide_keeps_its_newest_goals() -> None:
    graph, _ = MotionGraph.from_edges(3, [0, 1], [1, 2], np.array([1.0, 1.0]))
    rev_edge, rev_indptr = graph.reverse_index
    guide = GoalGuide(graph.edge_duration, rev_indptr, rev_edge, graph.edge_src, capacity=2)
    for t in ([2], [1], [2], [0], [2]):
        guide.heuristic(np.array(t, dtype=np.int64))
    assert guide.built == 3  # [2] stayed (used again before [0] came), [1] was dropped for [0]
    assert not GoalGuide(graph.edge_duration, rev_indptr, rev_edge, graph.edge_src, capacity=0).admits(
        graph.edge_duration
    )


def test_goals_guided_ahead_are_not_searched_again(warehouse, warehouse_lattice, warehouse_features) -> None:  # type: ignore[no-untyped-def]
    from shared.planning import Pose, Task

    planner = InProcessPlanner(warehouse_lattice, warehouse_features)
    pois = warehouse.grid.points_of_interest
    goals = [Pose(p.x, p.y) for p in pois] + [Pose(-100.0, -100.0)]  # the last is off the map: skipped
    assert planner.guide_goals(goals) == min(len(pois), planner.guide.capacity)
    built = planner.guide.built
    a, b = pois[0], pois[1]
    planner.plan(Task("t", Pose(a.x, a.y), Pose(b.x, b.y)), warehouse_features.initial_weights())
    assert planner.guide.built == built


def test_the_kernel_refuses_phi_columns_beyond_the_weights() -> None:
    graph, _ = MotionGraph.from_edges(3, [0, 1], [1, 2], np.array([1.0, 1.0]))
    h = np.zeros(3)
    pred = np.empty(3, dtype=np.int64)
    ptr, col, val = np.array([0, 1, 1], dtype=np.int64), np.array([5], dtype=np.int64), np.array([1.0])
    one, two = np.array([0], dtype=np.int64), np.array([2], dtype=np.int64)
    with pytest.raises(ValueError, match="outside its columns"):
        astar_w(
            graph.indptr, graph.edge_dst, graph.edge_duration, ptr, col, val, np.zeros(2), h, one, two, pred, np.inf
        )
    col[0] = 1  # in range: planned, the edge costing 1 + 1.0 x w[1]
    assert astar_w(
        graph.indptr,
        graph.edge_dst,
        graph.edge_duration,
        ptr,
        col,
        val,
        np.array([0.0, 2.0]),
        h,
        one,
        two,
        pred,
        np.inf,
    ) == (2, 4.0)
