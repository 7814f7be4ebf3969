"""The planner cache on robot types' style lattices: one graph per (map, style version, control set)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from shapely.geometry import box

from services.planner.cache import PlannerCache
from shared.contracts.common import LatticeSettings
from shared.contracts.planner import StyleRef
from shared.contracts.store import SpecVersionMsg
from shared.control_sets.style import DrivingStyle
from shared.errors import NotFound
from shared.lattice.config import LatticeConfig
from shared.maps.grid import OccupancyGrid
from shared.planning import Pose, Task
from shared.rules.geojson import spec_to_geojson
from shared.rules.model import Rule, RuleKind, Spec
from tests.style_example import small_style

GRID = OccupancyGrid(np.zeros((16, 16), dtype=np.int8), 0.5, name="floor")
SPEC = Spec((Rule("slow", RuleKind.SPEED_LIMIT_ZONE, box(2, 2, 6, 6), name="Slow", max_speed=0.5),))


def floor_version(v: int) -> SpecVersionMsg:
    """Version ``v`` of the floor's spec (every version the same rules)."""
    return SpecVersionMsg(
        spec_id="floor",
        version=v,
        parent=v - 1 or None,
        map_hash=GRID.content_hash(),
        author="a",
        message="m",
        created_at="t",
        geojson=spec_to_geojson(SPEC),
        weights=None,
        lattice=LatticeSettings.of(LatticeConfig()),
    )


@pytest.fixture(scope="module")
def style() -> DrivingStyle:
    return small_style()


def test_style_lattices_are_built_once_per_style_version_and_control_set(style: DrivingStyle) -> None:
    fetched: Counter[str] = Counter()
    version = floor_version(1)

    def fetch_style(robot_type: str, v: int) -> DrivingStyle:
        fetched[f"{robot_type}@{v}"] += 1
        return style

    cache = PlannerCache(lambda s, v: version, lambda h: GRID, fetch_style, max_bytes=2**30)
    site = cache.get("floor", 1)
    learned = cache.get("floor", 1, StyleRef(robot_type="tugger", version=1))
    full = cache.get("floor", 1, StyleRef(robot_type="tugger", version=1, control_set="full"))
    again = cache.get("floor", 1, StyleRef(robot_type="tugger", version=1))
    assert again is learned and fetched == {"tugger@1": 2} and len(cache) == 3
    g_site, g_learned, g_full = (c.local.planner.graph for c in (site, learned, full))
    assert g_learned.n_states == g_full.n_states and g_learned.n_edges < g_full.n_edges
    assert g_learned.n_edges != g_site.n_edges
    assert learned.local.dim == full.local.dim == site.local.dim  # the same rules on every lattice
    task = Task("t", Pose(0.5, 0.5, 0, 1), Pose(7.5, 7.5))
    w = np.zeros((1, learned.local.dim))
    [[on_e]], [[on_b]] = learned.local.plan_batch([task], w), full.local.plan_batch([task], w)
    assert on_e.cost >= on_b.cost - 1e-9  # E is a subset of B with the same trajectories
    no_styles = PlannerCache(lambda s, v: version, lambda h: GRID, max_bytes=2**30)
    with pytest.raises(NotFound, match="tugger@1"):
        no_styles.get("floor", 1, StyleRef(robot_type="tugger", version=1))


def test_memo_counts_add_up_over_versions_and_outlive_eviction() -> None:
    cache = PlannerCache(lambda s, v: floor_version(v), lambda h: GRID, max_bytes=1)  # keeps the newest version only
    task = Task("t", Pose(1.0, 1.0), Pose(7.0, 7.0))
    first = cache.get("floor", 1).local
    w = np.array([[float(c.initial) for c in first.constraints().constraints]])
    for _ in range(2):
        first.plan_batch([task], w)
    assert cache.memo_counts() == (1, 1)
    cache.get("floor", 2).local.plan_batch([task], w)
    assert len(cache) == 1 and cache.memo_counts() == (1, 2)  # version 1 is gone, its counts are not


def test_versions_with_the_same_rules_share_one_a_star_guide_and_its_bytes_count() -> None:
    cache = PlannerCache(lambda s, v: floor_version(v), lambda h: GRID, max_bytes=2**30)
    task = Task("t", Pose(1.0, 1.0), Pose(7.0, 7.0))
    one, two = cache.get("floor", 1).local, cache.get("floor", 2).local
    assert one.planner.guide is two.planner.guide  # the same rules, so the same floor
    before = cache.nbytes
    w = np.array([[float(c.initial) for c in one.constraints().constraints]])
    one.plan_batch([task], w)
    two.plan_batch([task], w)
    assert one.planner.guide.built == 1  # the second version reuses the first's heuristic
    assert cache.nbytes == before + one.planner.graph.n_states * 8
