"""Style lattices on a map: paths on a learned set versus the full set, rules on a learned lattice."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.learning import full_lattice, plan_style, style_planner
from shared.control_sets.spanning import greedy_spanner, neighbourhood_graph
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import InvalidInput
from shared.lattice.primitives import TRAJECTORY
from shared.planning import Pose, Task

WEIGHTS = ([1.0, 0.1, 0.1], [0.1, 1.0, 1.0], [0.5, 0.5, 0.5])
MARGIN = 3  # cells: the box reaches 3 cells from a state, so replacements of edges this far in stay on the map


@pytest.fixture(scope="module")
def learned(small_library: TrajectoryLibrary) -> dict[int, tuple[np.ndarray, np.ndarray, float]]:
    """Per weight index: (chosen, member, tau) of a greedy set of 8 connections per start."""
    out = {}
    for i, w in enumerate(WEIGHTS):
        graph = neighbourhood_graph(small_library, w)
        res = greedy_spanner(graph, 8)
        out[i] = (res.chosen, graph.member, res.t_error)
    return out


@settings(max_examples=20, deadline=None, derandomize=True)
@given(
    st.integers(0, 2),
    st.tuples(
        st.integers(MARGIN, 11 - MARGIN),
        st.integers(MARGIN, 11 - MARGIN),
        st.integers(0, 7),
        st.integers(0, 1),
        st.integers(MARGIN, 11 - MARGIN),
        st.integers(MARGIN, 11 - MARGIN),
    ),
)
def test_a_path_on_the_learned_set_is_never_cheaper_than_the_full_optimum_and_within_tau(
    open_builder: LatticeBuilder, learned: dict, wi: int, task_cells: tuple[int, int, int, int, int, int]
) -> None:
    x0, y0, h, v, x1, y1 = task_cells
    assume((x0, y0) != (x1, y1))
    w = np.asarray(WEIGHTS[wi])
    chosen, member, tau = learned[wi]
    task = Task("t", Pose(x0 + 0.5, y0 + 0.5, h, v), Pose(x1 + 0.5, y1 + 0.5))
    full = full_lattice(open_builder, w)
    best = plan_style(style_planner(full), full, task, w)
    states = np.concatenate([[full.graph.edge_src[best[0]]], full.graph.edge_dst[best]])
    xy = full.graph.state_xy(states)
    # the bound needs room for the replacement of every edge of the optimum (see the docstring of spanning)
    assume(bool((xy >= MARGIN).all() and (xy <= 12 - MARGIN).all()))
    sub = open_builder.build(chosen, member)
    path = plan_style(style_planner(sub), sub, task, w)
    c_full, c_sub = float(full.edge_costs(w)[best].sum()), float(sub.edge_costs(w)[path].sum())
    assert c_sub >= c_full * (1 - 1e-9)
    assert c_sub <= tau * c_full * (1 + 1e-9)


def test_every_edge_of_a_learned_lattice_is_an_edge_of_the_full_one(
    open_builder: LatticeBuilder, learned: dict, small_library: TrajectoryLibrary
) -> None:
    chosen, member, _ = learned[0]
    full = open_builder.build(small_library.usable, member)
    sub = open_builder.build(chosen, member)
    key = lambda lat: set(zip(lat.graph.edge_src.tolist(), lat.graph.edge_dst.tolist(), strict=True))  # noqa: E731
    assert key(sub) < key(full)
    assert sub.graph.n_edges < full.graph.n_edges / 3


def test_obstacles_remove_the_edges_whose_swept_path_they_cross(small_library: TrajectoryLibrary) -> None:
    from shared.maps.grid import OccupancyGrid

    cells = np.zeros((24, 24), dtype=np.int8)
    cells[:, 12] = 100  # a wall along x = 6 m
    builder = LatticeBuilder(OccupancyGrid(cells, 0.5), small_library, footprint_radius_m=0.0)
    member, _ = small_library.optimal_members([0.5, 0.5, 0.5])
    lat = builder.build(small_library.usable, member)
    x0 = lat.graph.state_xy(lat.graph.edge_src)[:, 0]
    x1 = lat.graph.state_xy(lat.graph.edge_dst)[:, 0]
    assert lat.graph.n_edges > 0
    assert not bool(((x0 < 6) & (x1 > 6)).any() or ((x0 > 6) & (x1 < 6)).any())


def test_the_primitive_table_carries_each_trajectory_for_the_rule_features(
    open_builder: LatticeBuilder, learned: dict, small_library: TrajectoryLibrary
) -> None:
    chosen, member, _ = learned[2]
    lat = open_builder.build(chosen, member, with_primitives=True)
    table = lat.graph.primitives
    assert table is not None and table.count == 4 * int(chosen.sum())
    assert bool((table.kind == TRAJECTORY).all())
    # every primitive ends where its edges end, and its duration is the trajectory's travel time
    e = np.arange(0, lat.graph.n_edges, 97)
    p = lat.graph.edge_primitive[e]
    moved = lat.graph.state_xy(lat.graph.edge_dst[e]) - lat.graph.state_xy(lat.graph.edge_src[e])
    assert np.allclose(moved, table.sample_xy[p, -1], atol=1e-9)
    assert np.allclose(lat.graph.edge_duration[e], table.duration[p])


def test_a_control_set_needs_feasible_members(open_builder: LatticeBuilder, small_library: TrajectoryLibrary) -> None:
    chosen = np.zeros(small_library.connections.count, dtype=np.bool_)
    with pytest.raises(InvalidInput, match="at least one connection"):
        open_builder.build(chosen, np.zeros(chosen.size, dtype=np.int64))
    bad = np.nonzero(~small_library.feasible.all(axis=1) & small_library.usable)[0][0]
    chosen[bad] = True
    member = np.zeros(chosen.size, dtype=np.int64)
    member[bad] = int(np.nonzero(~small_library.feasible[bad])[0][0])
    with pytest.raises(InvalidInput, match="feasible family member"):
        open_builder.build(chosen, member)
