"""The expansion planner (no precomputed graph) against the precomputed lattice of the same control set.

The map: 12 m x 12 m, 0.5 m cells, a wall at x = 6 m with a 2 m gap (y 4..6 m) and a block:

    y 12 +------------------------+
         |           #            |
         |           #     ##     |
       6 |                 ##     |
       4 |                        |
         |           #            |
       0 +-----------#------------+
         0           6           12 m
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from shared.control_sets.expansion import ExpansionPlanner
from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.learning import plan_style, style_planner
from shared.control_sets.spanning import greedy_spanner, neighbourhood_graph
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import InvalidInput, PlanningError
from shared.maps.grid import OCCUPIED, OccupancyGrid
from shared.planning import Pose, Task

WEIGHTS = ([1.0, 0.1, 0.1], [0.1, 1.0, 1.0], [0.5, 0.5, 0.5])


@pytest.fixture(scope="module")
def walled(small_library: TrajectoryLibrary) -> LatticeBuilder:
    cells = np.zeros((24, 24), dtype=np.int8)
    cells[:, 12] = OCCUPIED
    cells[8:12, 12] = 0  # the gap, y 4..6 m
    cells[12:18, 16:20] = OCCUPIED  # the block, x 8..10 m, y 6..9 m
    return LatticeBuilder(OccupancyGrid(cells, 0.5, name="walled"), small_library)


@pytest.fixture(scope="module")
def control_sets(small_library: TrajectoryLibrary) -> dict[tuple[int, str], tuple[np.ndarray, np.ndarray]]:
    """Per (weight index, full|learned): (chosen, member); learned is a greedy set of 8 per start."""
    out = {}
    for i, w in enumerate(WEIGHTS):
        graph = neighbourhood_graph(small_library, w)
        out[i, "full"] = (np.isfinite(graph.cost), graph.member)
        out[i, "learned"] = (greedy_spanner(graph, 8).chosen, graph.member)
    return out


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    st.tuples(st.integers(0, 2), st.sampled_from(["full", "learned"])),
    st.tuples(
        st.integers(0, 11),
        st.integers(0, 11),
        st.integers(0, 7),
        st.integers(0, 1),
        st.integers(0, 11),
        st.integers(0, 11),
    ),
)
def test_expansion_finds_the_optimal_cost_of_the_precomputed_lattice(
    walled: LatticeBuilder, control_sets: dict, case: tuple[int, str], cells: tuple[int, int, int, int, int, int]
) -> None:
    (wi, which), (x0, y0, h, v, x1, y1) = case, cells
    task = Task("t", Pose(x0 + 0.5, y0 + 0.5, h, v), Pose(x1 + 0.5, y1 + 0.5))
    w = np.asarray(WEIGHTS[wi])
    chosen, member = control_sets[wi, which]
    lat = walled.build(chosen, member)
    planner = style_planner(lat)
    try:
        sources, targets = planner.resolve_start(task), planner.resolve_goal(task)
    except PlanningError:
        assume(False)  # start or goal in the wall
        return
    expansion = ExpansionPlanner(walled, chosen, member, w)
    try:
        edges = plan_style(planner, lat, task, w)
    except PlanningError:
        with pytest.raises(PlanningError, match="unreachable"):
            expansion.plan("t", sources, targets)
        return
    best = float(lat.edge_costs(w)[edges].sum())
    path = expansion.plan("t", sources, targets)
    assert path.cost == pytest.approx(best, rel=1e-12, abs=1e-12)
    assert path.states[0] in sources and path.states[-1] in targets
    # every step of the path is an edge of the precomputed lattice with that primitive and cost
    g, costs = lat.graph, lat.edge_costs(w)
    total = 0.0
    for a, b, p in zip(path.states[:-1], path.states[1:], path.primitives, strict=True):
        out = np.arange(g.indptr[a], g.indptr[a + 1])
        match = out[(g.edge_dst[out] == b) & (g.edge_primitive[out] == p)]
        assert match.size == 1
        total += float(costs[match[0]])
    assert total == pytest.approx(path.cost, rel=1e-12)


def test_a_smaller_control_set_has_fewer_primitives_per_expansion(walled: LatticeBuilder, control_sets: dict) -> None:
    full = ExpansionPlanner(walled, *control_sets[0, "full"], WEIGHTS[0])
    learned = ExpansionPlanner(walled, *control_sets[0, "learned"], WEIGHTS[0])
    per_offset = np.diff(learned.ptr)
    assert int(per_offset.max()) <= 8  # k = 8 connections per start class, one rotation per offset
    assert learned.n_primitives == 4 * int(control_sets[0, "learned"][0].sum())
    assert full.n_primitives > 3 * learned.n_primitives


def test_bad_weights_are_refused(walled: LatticeBuilder, control_sets: dict) -> None:
    chosen, member = control_sets[0, "full"]
    with pytest.raises(InvalidInput, match="weights"):
        ExpansionPlanner(walled, chosen, member, [1.0, -0.5, 0.1])
    with pytest.raises(InvalidInput, match="weights"):
        ExpansionPlanner(walled, chosen, member, [1.0, 0.1])


def test_states_outside_the_lattice_are_refused(walled: LatticeBuilder, control_sets: dict) -> None:
    expansion = ExpansionPlanner(walled, *control_sets[0, "learned"], WEIGHTS[0])
    with pytest.raises(InvalidInput, match="sources"):
        expansion.plan("t", [expansion.n_states], [0])
    with pytest.raises(InvalidInput, match="targets"):
        expansion.plan("t", [0], [])
