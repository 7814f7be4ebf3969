from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shared.errors import InvalidInput, PlanningError
from shared.lattice.graph import MotionGraph
from shared.planning import InProcessPlanner, Pose, Task
from shared.rules.features import explicit_feature_matrix


@st.composite
def small_problems(draw: st.DrawFn) -> tuple[int, list[tuple[int, int]], list[float], np.ndarray, np.ndarray]:
    n = draw(st.integers(2, 9))
    m = draw(st.integers(1, 30))
    edges = [(draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))) for _ in range(m)]
    edges = [(a, b) for a, b in edges if a != b] or [(0, 1)]
    t = [draw(st.floats(0.1, 10.0)) for _ in edges]
    d = draw(st.integers(1, 3))
    phi = np.array([[draw(st.sampled_from([0.0, 0.0, 1.0, 2.5])) for _ in range(d)] for _ in edges])
    w = np.array([draw(st.floats(0.0, 5.0)) for _ in range(d)])
    return n, edges, t, phi, w


@settings(max_examples=150, deadline=None, derandomize=True)
@given(small_problems())
def test_optimal_cost_equals_networkx_on_random_multigraphs(problem: tuple) -> None:  # type: ignore[type-arg]
    n, edges, t, phi, w = problem
    graph, order = MotionGraph.from_edges(n, [a for a, _ in edges], [b for _, b in edges], t)
    planner = InProcessPlanner(graph, explicit_feature_matrix(phi[order], np.ones(phi.shape[1]), graph.edge_duration))
    ref = nx.MultiDiGraph()
    ref.add_nodes_from(range(n))
    for (a, b), tk, pk in zip(edges, t, phi, strict=True):
        ref.add_edge(a, b, cost=tk + float(pk @ w))
    task = Task("0->last", Pose(0, 0), Pose(n - 1, 0))
    try:
        expected = nx.dijkstra_path_length(ref, 0, n - 1, weight=lambda u, v, d: min(e["cost"] for e in d.values()))
    except nx.NetworkXNoPath:
        with pytest.raises(PlanningError, match="unreachable"):
            planner.plan(task, w)
        return
    res = planner.plan(task, w)
    assert res.cost == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert res.states[0] == 0 and res.states[-1] == n - 1
    assert (graph.edge_src[res.edges] == res.states[:-1]).all() and (graph.edge_dst[res.edges] == res.states[1:]).all()
    assert res.travel_time == pytest.approx(float(graph.edge_duration[res.edges].sum()))
    assert res.cost == pytest.approx(res.travel_time + float(res.phi @ w))


def test_batch_equals_single_plans_on_the_warehouse(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(3)
    f = warehouse_planner.features
    weights = np.vstack(
        [f.initial_weights(), np.zeros(f.dim), rng.uniform(f.lower, np.minimum(f.upper, 30.0), (3, f.dim))]
    )
    tasks = warehouse.tasks[:4]
    batch = warehouse_planner.plan_batch(tasks, weights)
    for k, w in enumerate(weights):
        for j, task in enumerate(tasks):
            single = warehouse_planner.plan(task, w)
            assert batch[k][j].cost == pytest.approx(single.cost, rel=1e-9)
            assert batch[k][j].task_id == task.task_id


def test_lattice_paths_are_timed_and_start_at_rest(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    g = warehouse_planner.graph
    res = warehouse_planner.plan(warehouse.tasks[0], np.zeros(warehouse_planner.dim))
    assert g.state_speed_level(res.states[0]) == 0
    assert (np.diff(res.arrival) > 0).all() and res.arrival[-1] == pytest.approx(res.travel_time)
    goal = warehouse.tasks[0].goal
    assert np.hypot(*(g.state_xy(res.states[-1]) - [goal.x, goal.y])) <= g.step_m
    fixed = Task("fixed", warehouse.tasks[0].start, Pose(goal.x, goal.y, heading=2, speed=0))
    end = warehouse_planner.plan(fixed, np.zeros(warehouse_planner.dim)).states[-1]
    assert g.state_heading(end) == 2 and g.state_speed_level(end) == 0


def test_hard_penalties_and_monotone_cost(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    f = warehouse_planner.features
    task = warehouse.tasks[1]
    free = warehouse_planner.plan(task, np.zeros(f.dim))
    hard = warehouse_planner.plan(task, np.where(f.signs > 0, np.inf, 0.0))
    assert (hard.phi[f.signs > 0] == 0).all()
    assert hard.travel_time >= free.travel_time - 1e-9


def test_start_and_goal_errors_are_clear(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    w = np.zeros(warehouse_planner.dim)
    good = warehouse.tasks[0]
    with pytest.raises(PlanningError, match=r"start \(0\.05, 0\.05\) m is inside an obstacle"):
        warehouse_planner.plan(Task("t", Pose(0.05, 0.05), good.goal), w)
    with pytest.raises(PlanningError, match=r"goal .* off the map"):
        warehouse_planner.plan(Task("t", good.start, Pose(500.0, 5.0)), w)


def test_unreachable_goal_on_a_split_floor() -> None:
    graph, _ = MotionGraph.from_edges(4, [0, 2], [1, 3], [1.0, 1.0])
    planner = InProcessPlanner(graph, explicit_feature_matrix(np.zeros((2, 1)), [1], graph.edge_duration))
    with pytest.raises(PlanningError, match="task a->d: the goal is unreachable"):
        planner.plan(Task("a->d", Pose(0, 0), Pose(3, 0)), [0.0])
    with pytest.raises(PlanningError, match="not a vertex"):
        planner.plan(Task("x", Pose(9, 0), Pose(3, 0)), [0.0])


@pytest.mark.parametrize(
    "w",
    [np.zeros(3), np.array([np.nan, 0.0]), np.array([-np.inf, 0.0]), np.array([-5.0, 0.0])],
)
def test_bad_weights_are_refused(w: np.ndarray) -> None:
    graph, _ = MotionGraph.from_edges(2, [0], [1], [1.0])
    planner = InProcessPlanner(graph, explicit_feature_matrix(np.ones((1, 2)), [1, 1], graph.edge_duration))
    with pytest.raises(InvalidInput) as err:
        planner.plan(Task("t", Pose(0, 0), Pose(1, 0)), w)
    assert err.value.field == "weights"


def test_start_equal_to_goal_is_an_empty_path(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    start = warehouse.tasks[0].start
    res = warehouse_planner.plan(Task("stay", start, Pose(start.x, start.y)), np.zeros(warehouse_planner.dim))
    assert res.edges.size == 0 and res.states.size == 1 and res.travel_time == 0.0 and res.cost == 0.0


def test_a_too_tight_bound_still_gives_the_optimum(warehouse, warehouse_planner) -> None:  # type: ignore[no-untyped-def]
    task, w = warehouse.tasks[2], np.zeros(warehouse_planner.dim)
    exact = warehouse_planner.plan(task, w)
    costs = warehouse_planner.edge_costs(w)
    src, dst = warehouse_planner.resolve_start(task), warehouse_planner.resolve_goal(task)
    bounded = warehouse_planner.plan_states("t", sources=src, targets=dst, costs=costs, w=w, limit=exact.cost / 2)
    assert bounded.cost == pytest.approx(exact.cost)


def test_kernel_refuses_inconsistent_arrays() -> None:
    from shared.planning._dijkstra import search

    indptr = np.array([0, 1, 1], dtype=np.int64)
    dst = np.array([1], dtype=np.int32)
    edge = np.array([0], dtype=np.int64)
    cost = np.array([1.0])
    out = np.empty(2, dtype=np.int64)
    one = np.array([0], dtype=np.int64)
    assert search(indptr, dst, indptr, edge, dst, cost, one, one + 1, out, out.copy(), np.inf) == 1
    with pytest.raises(ValueError, match="out of range"):
        search(indptr, dst, indptr, edge, dst, cost, one + 5, one, out, out.copy(), np.inf)
    with pytest.raises(TypeError, match="cost"):
        search(indptr, dst, indptr, edge, dst, cost.astype(np.float32), one, one, out, out.copy(), np.inf)
    with pytest.raises(ValueError, match="lengths"):
        search(indptr, dst, indptr, edge, dst, cost, one, one, out[:1], out.copy(), np.inf)


def test_a_paths_violations_are_the_sum_of_its_rows_of_phi_to_the_last_bit() -> None:
    rng = np.random.default_rng(3)
    n_edges = 40
    graph, order = MotionGraph.from_edges(41, list(range(40)), list(range(1, 41)), rng.uniform(1, 2, n_edges))
    magnitudes = 10.0 ** rng.integers(-6, 6, (n_edges, 5))  # sums that round differently in another order
    phi = np.where(rng.random((n_edges, 5)) < 0.4, rng.uniform(0, 1, (n_edges, 5)) * magnitudes, 0.0)
    planner = InProcessPlanner(graph, explicit_feature_matrix(phi[order], np.ones(5), graph.edge_duration))
    for edges in (rng.permutation(n_edges)[:25], np.arange(n_edges), np.zeros(0, dtype=np.int64)):
        want = planner.features.phi.tocsr()[edges].sum(axis=0)  # the sub-matrix's column sums
        got = planner.path_phi(edges)
        assert got.shape == (5,) and got.tobytes() == np.asarray(want, dtype=np.float64).ravel().tobytes()
