"""Chapter 4-5 instances on designed rules and on a site's own rules (small generated warehouse)."""

import numpy as np
import pytest

from shared.experiments.corridors import corridors
from shared.experiments.designed import STUDY_RULES, RuleSource
from shared.lattice import RoadmapConfig, build_roadmap
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.sites.warehouse import WarehouseConfig, generate_warehouse


@pytest.fixture(scope="module")
def sources() -> dict[str, RuleSource]:
    site = generate_warehouse(WarehouseConfig(width_m=36, height_m=24, seed=5, n_tasks=8))
    graph = build_roadmap(site.grid, RoadmapConfig(step_m=0.5, speeds_mps=(0.5, 1.0), connectivity=4))
    planner = InProcessPlanner(graph, feature_matrix(graph, site.spec, mode="count"))
    return {k: RuleSource("small", site, planner, site.tasks, k) for k in ("designed", "own")}


def test_a_designed_trial_learns_n_penalties_each_across_its_task(sources: dict[str, RuleSource]) -> None:
    src = sources["designed"]
    task = src.transport_tasks()[0]
    inst = src.single_task(task, 5, np.random.default_rng(2))
    f = inst.planner.features
    assert inst.columns.size == 5 and (f.signs[inst.columns] > 0).all() and inst.on_corridor == 1.0
    [way] = corridors(src.planner, [task])
    assert all(way.line.distance(f.constraints[int(i)].polygon) == 0.0 for i in inst.columns)
    assert f.mode == "count"


def test_an_own_rules_trial_takes_the_sites_penalties_nearest_the_task(sources: dict[str, RuleSource]) -> None:
    src = sources["own"]
    task = src.transport_tasks()[0]
    inst = src.single_task(task, 4, np.random.default_rng(2))
    assert inst.planner is src.planner and inst.columns.size == 4
    assert (src.planner.features.signs[inst.columns] > 0).all() and 0.0 <= inst.on_corridor <= 1.0


def test_a_session_gets_the_studys_median_specification_along_its_tasks(sources: dict[str, RuleSource]) -> None:
    src = sources["designed"]
    tasks = list(src.tasks[:5])
    planner = src.multi_task(tasks, np.random.default_rng(4))
    rules = {c.rule_id: c for c in planner.features.constraints}
    assert len(rules) == STUDY_RULES
    ways = corridors(src.planner, tasks)
    assert all(any(way.line.distance(c.polygon) == 0.0 for way in ways) for c in rules.values())
    assert sources["own"].multi_task(tasks, np.random.default_rng(4)) is src.planner
    assert all(w.length >= 8.0 for w in corridors(src.planner, src.transport_tasks()))
