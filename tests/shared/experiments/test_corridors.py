"""Rules designed along the tasks' corridors, on a small generated warehouse."""

import numpy as np
import pytest
from shapely.geometry import Point

from shared.experiments.corridors import (
    SPAN,
    corridors,
    design_spec,
    free_reach,
    nearest_constraints,
    rules_mix,
    study_mix,
    touches,
)
from shared.lattice import RoadmapConfig, build_roadmap
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.rules.model import RuleKind, Spec
from shared.sites.warehouse import WarehouseConfig, generate_warehouse


@pytest.fixture(scope="module")
def site_and_planner() -> tuple:
    site = generate_warehouse(WarehouseConfig(width_m=36, height_m=24, seed=5, n_tasks=8))
    graph = build_roadmap(site.grid, RoadmapConfig(step_m=0.5, speeds_mps=(0.5, 1.0), connectivity=4))
    return site, InProcessPlanner(graph, feature_matrix(graph, site.spec, mode="count"))


@pytest.mark.parametrize(("constraints", "per_road"), [(5, 1), (10, 1), (20, 1), (26, 2), (41, 2), (52, 2)])
def test_the_study_mix_spends_exactly_the_constraints_in_the_medians_proportions(
    constraints: int, per_road: int
) -> None:
    mix = study_mix(constraints, road_constraints=per_road)
    roads, avoid, speed = mix[RuleKind.ONE_WAY_ROAD], mix[RuleKind.AVOID_ZONE], mix[RuleKind.SPEED_LIMIT_ZONE]
    assert per_road * roads + avoid + speed == constraints and min(roads, avoid, speed) >= 1
    assert roads > speed >= avoid  # 13 : 7 : 5
    assert sum(rules_mix(21).values()) == 21


def test_free_reach_stops_at_the_first_obstacle_or_the_limit(site_and_planner: tuple) -> None:
    site, _ = site_and_planner
    g = site.grid
    x, y = 0.2 + 1.0, 1.5  # one metre east of the west wall's inner face (0.2 m thick)
    assert free_reach(g, Point(x, y), (-1.0, 0.0)) == pytest.approx(1.0, abs=g.resolution)
    assert free_reach(g, Point(x, y), (-1.0, 0.0), limit=0.5) == pytest.approx(0.5)


def test_every_designed_rule_covers_a_corridor_and_every_task_stays_drivable(site_and_planner: tuple) -> None:
    site, planner = site_and_planner
    tasks = list(site.tasks[:4])
    ways = corridors(planner, tasks)
    mix = rules_mix(12)
    spec = design_spec(planner, ways, mix, np.random.default_rng(3), grid=site.grid, name="r")
    assert len(spec.rules) == 12
    for kind, n in mix.items():
        assert sum(r.kind is kind for r in spec.rules) == n
    for k, rule in enumerate(spec.rules):
        assert touches(rule, ways[k % len(ways)], gap=0.0)  # rule k lies across corridor k mod T
        x0, y0, x1, y1 = rule.polygon.bounds
        assert min(x1 - x0, y1 - y0) <= 2 * SPAN + 1e-9
    f = feature_matrix(planner.graph, spec, mode="count")
    hard = np.where(f.signs > 0, np.inf, 0.0)
    probe = InProcessPlanner(planner.graph, f)
    for t in tasks:  # Lemma 2: a path that violates no penalty
        assert np.isfinite(probe.plan(t, hard).travel_time)
    fastest = [probe.plan(t, np.zeros(f.dim)) for t in tasks]
    assert sum(float((r.phi[f.signs > 0] > 0).sum()) for r in fastest) > 0  # the rules are in the fastest paths' way


def test_nearest_constraints_are_ordered_by_distance_to_the_corridor(site_and_planner: tuple) -> None:
    site, planner = site_and_planner
    way = corridors(planner, [site.tasks[0]])[0]
    pens = np.nonzero(planner.features.signs > 0)[0]
    cols, share = nearest_constraints(planner, way, pens, 4, np.random.default_rng(0))
    dist = {int(i): planner.features.constraints[int(i)].polygon.distance(way.line) for i in pens}
    assert cols.size == 4 and set(cols.tolist()) <= set(pens.tolist())
    assert max(dist[int(i)] for i in cols) <= min(d for i, d in dist.items() if i not in set(cols.tolist()))
    assert share == pytest.approx(np.mean([dist[int(i)] <= 1.0 for i in cols]))


def test_an_empty_specification_leaves_the_corridor_the_fastest_path(site_and_planner: tuple) -> None:
    site, planner = site_and_planner
    bare = InProcessPlanner(planner.graph, feature_matrix(planner.graph, Spec(()), mode="count"))
    [way] = corridors(bare, [site.tasks[1]])
    assert way.length == pytest.approx(bare.plan(site.tasks[1], np.zeros(0)).travel_time, rel=0.01)
