import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.lattice import build_lattice
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.rules.model import RuleKind
from shared.sites.depot import depot_site
from shared.sites.nav2 import route_graph_rules


@pytest.fixture(scope="module")
def depot():  # type: ignore[no-untyped-def]
    return depot_site(n_tasks=6)


def test_nav2_masks_and_route_graph_become_rules(depot) -> None:  # type: ignore[no-untyped-def]
    by_kind: dict[RuleKind, list] = {}  # type: ignore[type-arg]
    for r in depot.spec.rules:
        by_kind.setdefault(r.kind, []).append(r)
    assert len(by_kind[RuleKind.TWO_WAY_ROAD]) == 39  # 78 directed route edges, all paired
    limits = sorted({r.max_speed for r in by_kind[RuleKind.SPEED_LIMIT_ZONE]})
    assert limits == [0.75, 1.125]  # mask values 50 and 25: 50 % and 75 % of 1.5 m/s
    free = depot.grid.cells == 0
    for r in by_kind[RuleKind.AVOID_ZONE] + by_kind[RuleKind.SPEED_LIMIT_ZONE]:
        assert r.polygon.is_valid and r.polygon.area >= 0.25
        c = r.polygon.representative_point()
        row, col = depot.grid.world_to_cell(c.x, c.y)
        assert free[row, col], r.rule_id


def test_depot_plans_every_task(depot) -> None:  # type: ignore[no-untyped-def]
    g = build_lattice(depot.grid)
    f = feature_matrix(g, depot.spec)
    planner = InProcessPlanner(g, f)
    obey, free = planner.plan_batch(depot.tasks, np.vstack([f.initial_weights(), np.zeros(f.dim)]))
    assert len(obey) == len(depot.tasks) == 6
    assert all(a.travel_time >= b.travel_time - 1e-9 for a, b in zip(obey, free, strict=True))


def test_route_graph_errors_name_the_feature() -> None:
    doc = {
        "features": [
            {
                "type": "Feature",
                "properties": {"startid": 1},
                "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 0]]},
            }
        ]
    }
    with pytest.raises(InvalidInput) as err:
        route_graph_rules(doc)
    assert err.value.field == "features[0].properties"


def test_a_route_edge_to_a_node_that_does_not_exist_is_refused_naming_its_end() -> None:
    node = {"type": "Feature", "properties": {"id": 1}, "geometry": {"type": "Point", "coordinates": [0, 0]}}
    edge = {
        "type": "Feature",
        "properties": {"startid": 1, "endid": 7},
        "geometry": {"type": "LineString", "coordinates": [[0, 0], [4, 0]]},
    }
    with pytest.raises(InvalidInput) as err:
        route_graph_rules({"features": [node, edge]})
    assert err.value.field == "features[1].properties.endid" and err.value.got == "7"
    known = {"type": "Feature", "properties": {"id": 7}, "geometry": {"type": "Point", "coordinates": [4, 0]}}
    [road] = route_graph_rules({"features": [node, known, edge]})
    assert road.rule_id == "lane-1-7"
