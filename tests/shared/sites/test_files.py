from pathlib import Path

import numpy as np
import pytest

from shared.errors import FormatError
from shared.lattice import LatticeConfig, build_lattice
from shared.maps.grid import OCCUPIED, OccupancyGrid
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.sites.depot import DEPOT_DIR
from shared.sites.files import random_points_of_interest, site_from_files


def test_random_points_keep_their_clearance_and_are_seeded() -> None:
    cells = np.zeros((40, 40), dtype=np.int8)
    cells[:, 20] = OCCUPIED
    grid = OccupancyGrid(cells, 0.1)
    a = random_points_of_interest(grid, 10, np.random.default_rng(1), clearance_m=0.5)
    b = random_points_of_interest(grid, 10, np.random.default_rng(1), clearance_m=0.5)
    assert a == b and len({p.name for p in a}) == 10
    for p in a:
        assert abs(p.x - 2.05) > 0.5 and 0.5 <= p.x <= 3.5 and 0.5 <= p.y <= 3.5


def test_a_ros_map_without_rules_gets_tasks(tmp_path: Path) -> None:
    (tmp_path / "m.pgm").write_bytes(b"P5 30 30 255\n" + bytes([254]) * 900)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    site = site_from_files(tmp_path / "m.yaml", spec_path=None, n_tasks=4, seed=0)
    assert len(site.tasks) == 4 and site.spec.rules == ()


def test_the_points_made_for_a_map_are_on_the_lattice_it_is_planned_on() -> None:
    # `prefleet demo --map depot.yaml` (its default seed 7) picked a goal 0.5 m from a wall whose
    # nearest lattice node, 0.35 m away, lies within the footprint's reach: "inside an obstacle".
    config = LatticeConfig()
    sites = [site_from_files(DEPOT_DIR / "depot.yaml", spec_path=None, n_tasks=6, seed=s) for s in range(12)]
    graph = build_lattice(sites[0].grid, config)
    for site in sites:
        for p in site.grid.points_of_interest:
            assert graph.nearest_position(p.x, p.y) >= 0, p
    planner = InProcessPlanner(graph, feature_matrix(graph, sites[7].spec))
    assert len(planner.plan_batch(sites[7].tasks, np.zeros((1, 0)))[0]) == 6


def test_rules_off_the_map_are_refused_naming_the_file(tmp_path: Path) -> None:
    (tmp_path / "m.map").write_text("type octile\nheight 4\nwidth 4\nmap\n....\n....\n....\n....\n")
    (tmp_path / "r.json").write_text(
        '{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"kind": "avoid_zone"},'
        ' "geometry": {"type": "Polygon", "coordinates": [[[10,10],[12,10],[12,12],[10,10]]]}}]}'
    )
    with pytest.raises(FormatError) as err:
        site_from_files(tmp_path / "m.map", spec_path=tmp_path / "r.json", n_tasks=2, seed=0)
    assert err.value.path.endswith("r.json") and "overlaps the map" in err.value.expected
