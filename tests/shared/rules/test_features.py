"""Rules map onto exactly the right edges.

Every test uses the same floor: 4 m x 2 m, no obstacles, lattice step 0.5 m, so nodes sit at
x in {0.25, 0.75, ..., 3.75} and y in {0.25, 0.75, 1.25, 1.75}; speeds 0, 0.5, 1.0, 1.5 m/s::

    y=1.75  .  .  .  .  .  .  .  .
    y=1.25  .  .  .  .  .  .  .  .
    y=0.75  .  .  .  .  .  .  .  .
    y=0.25  .  .  .  .  .  .  .  .
          x=0.25 ...            3.75
"""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Polygon, box

from shared.lattice import LatticeConfig, MotionGraph, build_lattice
from shared.lattice.primitives import ROTATE, STRAIGHT
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner, Pose, Task
from shared.rules.features import FeatureMatrix, feature_matrix
from shared.rules.model import Rule, RuleKind, Spec


@pytest.fixture(scope="module")
def floor() -> MotionGraph:
    grid = OccupancyGrid(np.zeros((20, 40), dtype=np.int8), 0.1)
    return build_lattice(grid, LatticeConfig(step_m=0.5, footprint_radius_m=0.0))


def edge(g: MotionGraph, x: float, y: float, heading: int, *, s0: int, s1: int, kind: int = STRAIGHT) -> int:
    """The edge leaving node (x, y) with a given heading, start/end speed level and primitive kind."""
    assert g.primitives is not None
    pos = g.nearest_position(x, y)
    q = int(g.states_at_position(pos, heading, s0)[0])
    for e in range(g.indptr[q], g.indptr[q + 1]):
        p = g.edge_primitive[e]
        same_kind = g.primitives.kind[p] == kind and g.primitives.end_speed[p] == s1
        if same_kind and (kind != STRAIGHT or g.primitives.end_heading[p] == heading):
            return e
    raise AssertionError(f"no edge from ({x}, {y}) heading {heading} speed {s0}->{s1}")


def value(f: FeatureMatrix, e: int, column: int) -> float:
    return float(f.phi[e, column])


def test_one_way_road_direction(floor: MotionGraph) -> None:
    """A road y in [0.5, 1.5] heading east: column 0 = against (penalty), column 1 = follow (reward)."""
    f = feature_matrix(floor, Spec((Rule("r", RuleKind.ONE_WAY_ROAD, box(0, 0.5, 4, 1.5), (1.0, 0.0)),)), mode="count")
    east = edge(floor, 0.75, 0.75, 0, s0=2, s1=2)
    west = edge(floor, 1.25, 1.25, 4, s0=2, s1=2)
    north = edge(floor, 1.25, 0.25, 2, s0=2, s1=2)  # crosses the road: neither
    north_east = edge(floor, 0.75, 0.75, 1, s0=2, s1=2)  # 45 degrees off: still follows
    north_west = edge(floor, 1.25, 0.75, 3, s0=2, s1=2)  # 135 degrees off: against
    outside = edge(floor, 0.75, 0.25, 0, s0=2, s1=2)  # y = 0.25 never touches the road
    assert [value(f, e, 1) for e in (east, west, north, north_east, north_west, outside)] == [1, 0, 0, 1, 0, 0]
    assert [value(f, e, 0) for e in (east, west, north, north_east, north_west, outside)] == [0, 1, 0, 0, 1, 0]
    turn = edge(floor, 1.25, 0.75, 0, s0=0, s1=0, kind=ROTATE)
    assert value(f, turn, 0) == value(f, turn, 1) == 0  # turning in place travels no direction
    assert f.signs.tolist() == [1, -1]


def test_speed_limit_zone_flags_only_edges_too_fast_inside(floor: MotionGraph) -> None:
    """Zone x in [2, 4] limited to 0.5 m/s."""
    f = feature_matrix(
        floor, Spec((Rule("s", RuleKind.SPEED_LIMIT_ZONE, box(2, 0, 4, 2), max_speed=0.5),)), mode="count"
    )
    slow_inside = edge(floor, 2.75, 0.75, 0, s0=1, s1=1)
    fast_inside = edge(floor, 2.75, 0.75, 0, s0=2, s1=2)
    speeding_up = edge(floor, 2.75, 0.75, 0, s0=1, s1=2)  # 0.5 -> 1.0 m/s exceeds the limit
    fast_outside = edge(floor, 0.75, 0.75, 0, s0=3, s1=3)
    entering_fast = edge(floor, 1.75, 0.75, 0, s0=2, s1=2)  # samples at x = 1.875, 2.0 (boundary), 2.125, 2.25
    got = [value(f, e, 0) for e in (slow_inside, fast_inside, speeding_up, fast_outside, entering_fast)]
    assert got == [0, 1, 1, 0, 1]


def test_polygon_boundary_and_holes(floor: MotionGraph) -> None:
    """Avoid zone x >= 2.25 (its edge passes through the nodes at x = 2.25), and a zone with a hole."""
    f = feature_matrix(floor, Spec((Rule("a", RuleKind.AVOID_ZONE, box(2.25, 0, 4, 2)),)), mode="count")
    assert value(f, edge(floor, 1.75, 0.75, 0, s0=1, s1=1), 0) == 1  # ends on the boundary: enters
    assert (
        value(f, edge(floor, 2.25, 0.75, 4, s0=1, s1=1), 0) == 0
    )  # leaves from the boundary: its start is not re-checked
    assert value(f, edge(floor, 1.25, 0.75, 0, s0=1, s1=1), 0) == 0
    ring = Polygon(box(0, 0, 4, 2).exterior.coords, [box(1, 0.5, 3, 1.5).exterior.coords])
    g = feature_matrix(floor, Spec((Rule("h", RuleKind.AVOID_ZONE, ring),)), mode="count")
    assert value(g, edge(floor, 1.75, 0.75, 0, s0=1, s1=1), 0) == 0  # inside the hole
    assert value(g, edge(floor, 1.75, 0.25, 0, s0=1, s1=1), 0) == 1


def test_time_and_length_features(floor: MotionGraph) -> None:
    spec = Spec((Rule("a", RuleKind.AVOID_ZONE, box(2.0, 0, 4, 2)),))
    e = edge(floor, 1.75, 0.75, 0, s0=1, s1=1)  # 0.5 m at 0.5 m/s = 1 s; 3 of 4 samples at x >= 2.0
    assert value(feature_matrix(floor, spec, "time"), e, 0) == pytest.approx(0.75)
    assert value(feature_matrix(floor, spec, "length"), e, 0) == pytest.approx(0.375)
    assert value(feature_matrix(floor, spec, "count"), e, 0) == 1


def test_bounds_follow_thesis_5_2_2_and_keep_costs_positive(floor: MotionGraph) -> None:
    spec = Spec(
        (
            Rule("a", RuleKind.AVOID_ZONE, box(3, 0, 4, 2)),
            Rule("r1", RuleKind.ONE_WAY_ROAD, box(0, 0.5, 4, 1.5), (1.0, 0.0)),
            Rule("r2", RuleKind.ONE_WAY_ROAD, box(0, 1.0, 4, 2.0), (1.0, 0.0)),  # overlaps r1 on y in [1, 1.5]
        )
    )
    f = feature_matrix(floor, spec, eps=1e-3, mode="count")
    total = float(floor.edge_duration.sum())
    assert f.upper[0] == pytest.approx(total) and f.lower[0] == 0.0  # penalty: [0, sum of t]
    assert f.upper[1] == pytest.approx(total) and f.upper[3] == pytest.approx(total)
    assert f.upper[2] == 0.0 and f.lower[2] < 0  # reward: [l, 0]
    follow = f.phi[:, 2].toarray().ravel() > 0
    overlap = follow & (f.phi[:, 4].toarray().ravel() > 0)
    assert overlap.any()
    w = np.where(f.signs > 0, 0.0, f.lower)  # every reward at its most negative
    costs = f.edge_costs(floor.edge_duration, w)
    assert (costs >= 1e-3 * floor.edge_duration - 1e-12).all()
    assert costs[overlap].min() == pytest.approx((1e-3 * floor.edge_duration[overlap]).min(), rel=0.3)
    np.testing.assert_allclose(f.initial_weights(), np.where(f.signs > 0, f.upper, f.lower))
    solo = feature_matrix(floor, Spec((spec.rules[1],)), eps=1e-3, mode="count")
    t_min = floor.edge_duration[solo.phi[:, 1].toarray().ravel() > 0].min()
    assert solo.lower[1] == pytest.approx(-(1 - 1e-3) * t_min)  # exactly the thesis' -(1 - eps) t_min


def test_time_mode_penalty_bound_scales_with_the_smallest_entry(floor: MotionGraph) -> None:
    f = feature_matrix(floor, Spec((Rule("a", RuleKind.AVOID_ZONE, box(2.0, 0, 4, 2)),)), "time")
    smallest = f.phi[:, 0].data.min()
    assert f.upper[0] == pytest.approx(floor.edge_duration.sum() / smallest)


def test_seconds_of_violation_do_not_depend_on_the_lattice_step() -> None:
    """A 24 x 12 m hall crossed by an avoid zone x in [8, 16] (no way round) and a road x in [16, 24].

    With ``time`` features a weight means seconds of cost per second of violation, so the same
    weights give the same violation on 0.25, 0.5 and 1.0 m lattices (within 5 %), and path costs
    differ only by what the lattices' travel times differ (their primitives accelerate per step).
    Counting edges instead makes the same weights mean four times more on the finest lattice.
    """
    grid = OccupancyGrid(np.zeros((120, 240), np.int8), 0.1, (0.0, 0.0))
    spec = Spec(
        (
            Rule("zone", RuleKind.AVOID_ZONE, box(8, 0, 16, 12)),
            Rule("road", RuleKind.ONE_WAY_ROAD, box(16, 4, 24, 8), (1.0, 0.0)),
        )
    )
    tasks = [Task("across", Pose(2.0, 6.0), Pose(22.0, 6.0)), Task("diagonal", Pose(2.0, 2.0), Pose(22.0, 10.0))]
    w = np.array([2.0, 1.0, -0.5])
    got: dict[str, dict[float, list[tuple[float, float, float, float]]]] = {"time": {}, "count": {}}
    for step in (0.25, 0.5, 1.0):
        graph = build_lattice(grid, LatticeConfig(step_m=step))
        for mode in ("time", "count"):
            planner = InProcessPlanner(graph, feature_matrix(graph, spec, mode=mode))  # type: ignore[arg-type]
            [paths] = planner.plan_batch(tasks, (w if mode == "time" else np.zeros(3))[None, :])
            [free] = planner.plan_batch(tasks, np.zeros((1, 3)))
            got[mode][step] = [(p.phi[0], p.phi[2], p.cost, f.travel_time) for p, f in zip(paths, free, strict=True)]
    for k in range(len(tasks)):
        zone = [got["time"][s][k][0] for s in (0.25, 0.5, 1.0)]
        lane = [got["time"][s][k][1] for s in (0.25, 0.5, 1.0)]
        assert max(zone) / min(zone) < 1.05 and max(lane) / min(lane) < 1.25, (zone, lane)
        assert zone[0] == pytest.approx(8.0 / 1.5, rel=0.05)  # 8 m of zone at the top speed
        cost = [got["time"][s][k][2] for s in (0.25, 0.5, 1.0)]
        free = [got["time"][s][k][3] for s in (0.25, 0.5, 1.0)]
        assert abs(cost[2] - cost[0]) <= abs(free[2] - free[0]) + 0.05 * cost[0], (cost, free)
        edges = [got["count"][s][k][0] for s in (0.25, 0.5, 1.0)]
        assert edges[0] / edges[2] > 3.0  # counts: the finest lattice counts about 4x the edges
