"""Snapping via-points to the lattice: exact against brute force, and on a real lattice."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.corrections.features import correction_features, planner_weights
from shared.learning.corrections.snap import join_drawn, snap
from shared.planning import InProcessPlanner
from tests.shared.learning.corrections.grid3 import grid3, task
from tests.shared.learning.floor import ACROSS, floor


def test_grid_snap_is_the_cheapest_walk_through_the_via_points() -> None:
    planner, f, edges = grid3()
    rng = np.random.default_rng(2)
    v = planner_weights(rng.uniform(0, 3, f.n_cells), rng.uniform(1, 2, f.n_motions))
    costs = planner.edge_costs(v)
    g = nx.DiGraph()
    for (a, b), c in zip(edges, costs, strict=True):
        g.add_edge(a, b, weight=float(c))
    for via in ([4], [2, 6], [8, 3]):
        path = snap(planner, task(0, 7), [(x, 0.0) for x in via], v)
        stops = [0, *via, 7]
        expected = sum(nx.dijkstra_path_length(g, a, b) for a, b in itertools.pairwise(stops))
        assert path.cost == pytest.approx(expected)
        walk = iter(path.states.tolist())
        assert all(stop in walk for stop in stops)  # the via-points are passed in this order


def test_lattice_snap_passes_the_via_point_and_chooses_its_heading_for_the_whole_path() -> None:
    graph = floor()
    f = correction_features(graph, 0.25)
    planner = InProcessPlanner(graph, f.matrix())
    v = planner_weights(np.ones(f.n_cells), np.ones(f.n_motions))
    free = planner.plan(ACROSS, v)
    path = snap(planner, ACROSS, [(4.25, 0.75)], v)
    via_pos = graph.nearest_position(4.25, 0.75)
    assert via_pos in graph.state_position(path.states).tolist()
    # greedy chaining (cheapest arrival at the via-point, then on from there) can only cost more
    to_via = planner.plan_states(
        "a",
        sources=planner.resolve_start(ACROSS),
        targets=graph.states_at_position(via_pos),
        costs=planner.edge_costs(v),
        w=v,
    )
    on = planner.plan_states(
        "b", sources=to_via.states[-1:], targets=planner.resolve_goal(ACROSS), costs=planner.edge_costs(v), w=v
    )
    assert free.cost < path.cost <= to_via.cost + on.cost + 1e-9
    assert np.all(graph.edge_dst[path.edges[:-1]] == graph.edge_src[path.edges[1:]])


def test_via_point_off_the_floor_is_refused() -> None:
    graph = floor()
    f = correction_features(graph, 0.25)
    planner = InProcessPlanner(graph, f.matrix())
    with pytest.raises(InvalidInput, match=r"via\[0\]"):
        snap(planner, ACROSS, [(40.0, 1.0)], np.zeros(f.dim))


def test_drawn_sub_path_replaces_the_middle_of_the_shown_path() -> None:
    graph = floor()
    f = correction_features(graph, 0.25)
    planner = InProcessPlanner(graph, f.matrix())
    v = planner_weights(np.ones(f.n_cells), np.ones(f.n_motions))
    shown = planner.plan(ACROSS, v)  # straight along y = 2.25
    drawn = [(2.75, 2.25), (3.5, 0.75), (4.5, 0.75), (5.25, 2.25)]  # under the block and back
    q = join_drawn(planner, shown, drawn, v)
    leave = int(np.argmin(np.abs(shown.poses[:, 0] - 2.75)))
    rejoin = int(np.argmin(np.abs(shown.poses[:, 0] - 5.25)))
    assert q.edges[:leave].tolist() == shown.edges[:leave].tolist()  # P's start is kept
    assert q.edges[-(shown.edges.size - rejoin) :].tolist() == shown.edges[rejoin:].tolist()  # and its end
    assert q.poses[:, 1].min() <= 0.75 + 1e-9 and q.travel_time > shown.travel_time
    assert np.all(graph.edge_dst[q.edges[:-1]] == graph.edge_src[q.edges[1:]])
    with pytest.raises(InvalidInput, match="drawn"):
        join_drawn(planner, shown, drawn[:1], v)
    with pytest.raises(InvalidInput, match=r"^drawn\[1\]: expected a point on free floor"):  # it named via[1]
        join_drawn(planner, shown, [drawn[0], (40.0, 1.0), drawn[-1]], v)
