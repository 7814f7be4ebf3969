"""A planner worker's snapping and cost-map operations over its cache, without a bus."""

from __future__ import annotations

import numpy as np
import pytest
from prometheus_client import CollectorRegistry, generate_latest

from services.planner.cache import PlannerCache
from services.planner.worker import PlannerOps
from shared.contracts import planner as pl
from shared.contracts.common import TaskMsg
from shared.contracts.store import SpecVersionMsg
from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.rules.geojson import spec_to_geojson
from shared.rules.model import Spec
from tests.shared.learning.floor import ACROSS, CORNER
from tests.shared.sessions.floor_world import LATTICE

GRID = OccupancyGrid(np.zeros((40, 80), dtype=np.int8), 0.1)


def ops() -> PlannerOps:
    def fetch_spec(spec_id: str, version: int) -> SpecVersionMsg:
        return SpecVersionMsg(
            spec_id=spec_id,
            version=version,
            parent=version - 1 or None,
            map_hash=GRID.content_hash(),
            author="t",
            message="m",
            created_at="t",
            geojson=spec_to_geojson(Spec((CORNER,) * (version % 2), "floor")),
            weights=None,
            lattice=LATTICE,
        )

    return PlannerOps(PlannerCache(fetch_spec, lambda h: GRID, max_bytes=2**30))


def test_snap_and_cost_map_on_the_rules_and_on_the_corrections_features() -> None:
    worker = ops()
    rules = pl.SpecRef(spec_id="floor", spec_version=1)
    cells = pl.SpecRef(spec_id="floor", spec_version=1, cells_m=0.5)
    cmap = worker.cost_map(pl.CostMapGet(spec=cells))
    assert cmap.dim == worker.cache.get("floor", 1, cells_m=0.5).local.dim > len(cmap.motions) > 0
    assert (
        worker.cache.get("floor", 2, cells_m=0.5).local.planner
        is worker.cache.get("floor", 1, cells_m=0.5).local.planner
    )
    with pytest.raises(InvalidInput, match="cells_m"):
        worker.cost_map(pl.CostMapGet(spec=rules))
    task = TaskMsg.of(ACROSS)
    w = np.zeros(1)
    via = worker.snap(pl.Snap(spec=rules, task=task, weights=w, via=np.array([[4.0, 0.25]]))).result
    assert np.hypot(*(via.poses[:, :2] - [4.0, 0.25]).T).min() <= 0.3
    again = worker.snap(pl.Snap(spec=rules, task=task, weights=w, edges=via.edges)).result
    assert np.array_equal(again.edges, via.edges) and again.travel_time == pytest.approx(via.travel_time)
    drawn = np.array([[3.0, 3.5], [5.0, 3.5]])
    joined = worker.snap(pl.Snap(spec=cells, task=task, weights=np.ones(cmap.dim), drawn=drawn, shown=via.edges)).result
    assert joined.poses[:, 1].max() >= 3.25 and np.array_equal(joined.edges[:2], via.edges[:2])  # leaves it, rejoins
    assert joined.phi.size == cmap.dim
    for bad, field in (
        ({"edges": via.edges[1:]}, "edges"),  # not from the start
        ({"edges": via.edges[::-1]}, "edges"),  # not connected
        ({"drawn": drawn}, "shown"),
        ({"via": np.zeros((0, 2))}, "via"),
        ({"via": np.array([[4.0, 0.25]]), "edges": via.edges}, "correction"),
    ):
        with pytest.raises(InvalidInput) as err:
            worker.snap(pl.Snap(spec=rules, task=task, weights=w, **bad))
        assert err.value.field == field


def test_the_memo_counts_are_exported_as_counters() -> None:
    registry = CollectorRegistry()
    worker = ops()
    PlannerOps(worker.cache, registry)
    plan = pl.PlanBatch(
        spec=pl.SpecRef(spec_id="floor", spec_version=1), tasks=[TaskMsg.of(ACROSS)], weights=np.ones((1, 1))
    )
    for _ in range(3):
        worker.plan(plan)
    text = generate_latest(registry).decode()
    assert "# TYPE prefleet_planner_memo_hits_total counter" in text
    assert "prefleet_planner_memo_hits_total 2.0" in text and "prefleet_planner_memo_misses_total 1.0" in text
