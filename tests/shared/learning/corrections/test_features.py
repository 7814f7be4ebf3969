"""Environment and motion features of thesis 9.1 on a real lattice and on the 3 x 3 grid."""

from __future__ import annotations

import numpy as np

from shared.lattice import LatticeConfig, MotionGraph, build_lattice
from shared.lattice.primitives import ARC, ROTATE
from shared.learning.corrections.features import CorrectionFeatures, correction_features, planner_weights
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner, Pose, Task
from tests.shared.learning.corrections.grid3 import grid3, move_cost, task


def small_lattice() -> tuple[MotionGraph, CorrectionFeatures]:
    grid = OccupancyGrid(np.zeros((40, 60), dtype=np.int8), 0.1)  # 6 m x 4 m open floor
    g = build_lattice(grid, LatticeConfig(step_m=0.5, speeds_mps=(0.0, 0.5, 1.0), footprint_radius_m=0.0))
    return g, correction_features(g, 0.25)


def test_each_edge_spreads_its_length_over_the_cells_it_crosses() -> None:
    g, f = small_lattice()
    lengths = g.edge_length()
    np.testing.assert_allclose(np.asarray(f.env.sum(axis=1)).ravel(), lengths, atol=1e-9)
    # a straight move east from (x, y) credits only cells whose centre lies on y's row, between x and x + step
    prims = g.primitives
    east = np.nonzero((prims.kind[g.edge_primitive] == 0) & (prims.start_heading[g.edge_primitive] == 0))[0]
    e = int(east[0])
    x0, y0 = g.position_xy[g.state_position(g.edge_src[e])]
    cells = f.env[e].indices
    centres = f.cost_map.centres()[cells]
    assert np.all(np.abs(centres[:, 1] - y0) <= 0.25)
    assert np.all((centres[:, 0] > x0 - 0.25) & (centres[:, 0] < x0 + 0.75))


def test_motion_primitives_do_not_depend_on_the_heading() -> None:
    g, f = small_lattice()
    prims = g.primitives
    p = g.edge_primitive
    turn = (prims.end_heading[p] - prims.start_heading[p]) % 8
    key = np.column_stack([prims.kind[p], turn, prims.start_speed[p], prims.end_speed[p]])
    for k in np.unique(key, axis=0):
        ids = np.unique(f.motion[(key == k).all(axis=1)])
        assert ids.size == 1  # one b_l for every heading
    names = f.motion_names
    left_arcs = (prims.kind[p] == ARC) & (turn == 1)  # heading + 45 degrees: counter-clockwise, a left turn
    assert all("left" in names[i] for i in np.unique(f.motion[left_arcs]))
    rotations = prims.kind[p] == ROTATE
    assert all(names[i].startswith("rotate") for i in np.unique(f.motion[rotations]))
    assert len(names) == f.n_motions == len(set(names))


def test_planned_cost_is_eq_9_5() -> None:
    """``t(P) + [phi, eta] . [w, u - 1]`` equals ``phi(P) w + eta(P) u`` recomputed from the moves."""
    planner, f, edges = grid3()
    rng = np.random.default_rng(3)
    w, u = rng.uniform(0, 3, f.n_cells), rng.uniform(1, 3, f.n_motions)
    path = planner.plan(task(0, 8), planner_weights(w, u))
    phi, eta = f.split(path.phi)
    moves = [edges[e] for e in path.edges]
    assert np.isclose(path.cost, move_cost(moves, w, u))
    assert np.isclose(path.cost, phi @ w + eta @ u)
    assert np.isclose(eta.sum(), path.travel_time)  # every edge is one primitive: sum_l eta_l(P) = t(P)


def test_lattice_plan_uses_the_cheap_cells() -> None:
    """A band of expensive cells across the floor is driven around when a cheap way exists."""
    g, f = small_lattice()
    planner = InProcessPlanner(g, f.matrix())
    c = f.cost_map.centres()
    w = np.ones(f.n_cells)
    w[(c[:, 0] > 2.5) & (c[:, 0] < 3.5) & (c[:, 1] < 2.5)] = 50.0  # a wall of cost with a gap at the top
    t = Task("t", Pose(0.75, 0.75), Pose(5.25, 0.75))
    path = planner.plan(t, planner_weights(w, np.ones(f.n_motions)))
    straight = planner.plan(t, planner_weights(np.ones_like(w), np.ones(f.n_motions)))
    assert path.poses[:, 1].max() > 2.5 > straight.poses[:, 1].max()
