import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.planning import InProcessPlanner
from shared.rules.geojson import spec_from_geojson, spec_to_geojson
from shared.rules.model import RuleKind
from shared.sites.warehouse import WarehouseConfig, generate_warehouse


def test_same_seed_same_site_other_seed_other_site() -> None:
    a, b, c = (generate_warehouse(WarehouseConfig(seed=s)) for s in (3, 3, 4))
    assert a.grid.content_hash() == b.grid.content_hash()
    assert spec_to_geojson(a.spec) == spec_to_geojson(b.spec)
    assert [t.task_id for t in a.tasks] == [t.task_id for t in b.tasks]
    assert a.grid.content_hash() != c.grid.content_hash()


def test_sample_spec_has_every_rule_kind_and_is_valid_geojson(warehouse) -> None:  # type: ignore[no-untyped-def]
    kinds = {r.kind for r in warehouse.spec.rules}
    assert kinds == set(RuleKind)
    assert len(warehouse.spec.rules) >= 20
    names = {r.rule_id for r in warehouse.spec.rules}
    assert {"assembly-line", "break-area", "dock-apron", "main-road", "charging-area"} <= names
    again = spec_from_geojson(spec_to_geojson(warehouse.spec), bounds=warehouse.grid.bounds)
    assert [r.rule_id for r in again.rules] == [r.rule_id for r in warehouse.spec.rules]
    kinds_of_pois = {p.kind for p in warehouse.grid.points_of_interest}
    assert kinds_of_pois == {"dock", "rack", "charger", "station"}


def test_every_poi_is_reachable_and_w0_paths_obey_every_rule(  # type: ignore[no-untyped-def]
    warehouse, warehouse_planner: InProcessPlanner
) -> None:
    g = warehouse_planner.graph
    for p in warehouse.grid.points_of_interest:
        assert g.nearest_position(p.x, p.y) >= 0, p.name
    f = warehouse_planner.features
    obey, free = warehouse_planner.plan_batch(warehouse.tasks, np.vstack([f.initial_weights(), np.zeros(f.dim)]))
    for a, b in zip(obey, free, strict=True):
        assert (a.phi[f.signs > 0] == 0).all(), a.task_id
        assert a.travel_time >= b.travel_time - 1e-9
    assert any(b.phi[f.signs > 0].sum() > 0 for b in free)  # ignoring the rules breaks some


def test_size_limits_are_validated() -> None:
    with pytest.raises(InvalidInput) as err:
        WarehouseConfig(width_m=5.0)
    assert err.value.field == "size"


def test_the_smallest_documented_warehouse_is_generated() -> None:
    from shared.sites.warehouse import WarehouseConfig, generate_warehouse

    site = generate_warehouse(WarehouseConfig(width_m=30.0, height_m=22.0, seed=7, n_tasks=2))
    assert site.grid.cells.shape == (220, 300) and site.spec.rules
