"""The depot's masks and route graph written as a site owner's tools write them mean the same rules.

A mask is read by map-frame position as Nav2's costmap filters read it, so a mask cropped to its
zones with its own origin, or drawn at another resolution, gives the depot's zones; a mask at
another resolution or origin than the map is not read cell for cell. A speed mask in ``raw``
mode, negated, or read with another filter info (absolute m/s, Nav2's default base 0 and
multiplier 1) gives the depot's limits. A route graph with MultiLineString edges and extra
properties gives the same roads.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely

from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.maps.ros import load_ros_map
from shared.rules.model import Rule, RuleKind
from shared.sites.depot import DEPOT_DIR
from shared.sites.nav2 import Nav2Options, SpeedFilterInfo, keepout_rules, nav2_site, speed_rules
from tests.shared.sites.nav2_files import depot_graph, depot_pixels, write_p5, write_yaml

BASE = load_ros_map(DEPOT_DIR / "depot.yaml")
KEEPOUT = keepout_rules(BASE, load_ros_map(DEPOT_DIR / "depot_keepout.yaml"))
SPEED = speed_rules(BASE, load_ros_map(DEPOT_DIR / "depot_speed.yaml"), 1.5)
SPEED_YAML = {"mode": "scale", "occupied_thresh": 1.0, "free_thresh": 0.0}


def _same_zones(got: list[Rule], want: list[Rule], tolerance: float = 0.0) -> None:
    """Same kinds and limits, and each limit's zones cover the same area (up to ``tolerance`` of it)."""
    assert Counter((r.kind, r.max_speed) for r in got) == Counter((r.kind, r.max_speed) for r in want)
    for limit in {r.max_speed for r in want}:
        a = shapely.union_all([r.polygon for r in got if r.max_speed == limit])
        b = shapely.union_all([r.polygon for r in want if r.max_speed == limit])
        assert a.symmetric_difference(b).area <= tolerance * b.area + 1e-9, limit


def test_a_keepout_mask_cropped_to_its_zones_with_its_own_origin_gives_the_same_zones(tmp_path: Path) -> None:
    px = depot_pixels("depot_keepout.pgm")  # top image row first: rows cut at the bottom move the origin up
    write_p5(tmp_path / "k.pgm", px[5:-40, 60:-20])  # the zones lie in x 16.5..29, y 2.4..15
    mask = load_ros_map(write_yaml(tmp_path / "k.yaml", "k.pgm", origin=[60 * 0.05, 40 * 0.05, 0.0]))
    assert mask.cells.shape != BASE.cells.shape
    _same_zones(keepout_rules(BASE, mask), KEEPOUT)


def test_a_keepout_mask_at_another_resolution_gives_the_same_zones(tmp_path: Path) -> None:
    write_p5(tmp_path / "k.pgm", depot_pixels("depot_keepout.pgm")[::2, ::2])
    mask = load_ros_map(write_yaml(tmp_path / "k.yaml", "k.pgm", resolution=0.1))
    _same_zones(keepout_rules(BASE, mask), KEEPOUT, tolerance=0.1)


def test_a_mask_at_another_resolution_is_read_by_position_not_cell_for_cell() -> None:
    # a 2 x 2 m free map at 0.05 m; a mask of the same 40 x 40 cells at 0.1 m, painted on its
    # cells 5..10: the keep-out lies at 0.5..1.1 m (read cell for cell it would be 0.25..0.55 m)
    base = OccupancyGrid(np.zeros((40, 40), dtype=np.int8), 0.05)
    cells = np.zeros((40, 40), dtype=np.int8)
    cells[5:11, 5:11] = 100
    (zone,) = keepout_rules(base, OccupancyGrid(cells, 0.1))
    assert zone.polygon.symmetric_difference(shapely.box(0.5, 0.5, 1.1, 1.1)).area < 1e-9
    (moved,) = keepout_rules(base, OccupancyGrid(cells, 0.1, (-0.2, 0.3)))  # and its own origin moves it
    assert moved.polygon.symmetric_difference(shapely.box(0.3, 0.8, 0.9, 1.4)).area < 1e-9


def test_a_mask_off_the_map_is_refused_naming_the_field() -> None:
    mask = load_ros_map(DEPOT_DIR / "depot_keepout.yaml")
    far = OccupancyGrid(mask.cells, mask.resolution, (100.0, 0.0))
    with pytest.raises(InvalidInput) as err:
        nav2_site(BASE, keepout=far)
    assert err.value.field == "keepout" and "overlapping the map's area" in (err.value.expected or "")
    with pytest.raises(InvalidInput) as err:
        speed_rules(BASE, far, 1.5, field="--speed")
    assert err.value.field == "--speed" and err.value.got == "'(100, 0, 130.2, 15.35) m'"


def _raw_speed_mask(tmp_path: Path, by_pixel: dict[int, int]) -> OccupancyGrid:
    """The depot's speed mask in ``mode: raw``: each of its pixels ``p`` written as ``by_pixel[p]``."""
    px = depot_pixels("depot_speed.pgm")
    raw = np.zeros_like(px)
    for pixel, value in by_pixel.items():
        raw[px == pixel] = value
    write_p5(tmp_path / "s.pgm", raw)
    return load_ros_map(write_yaml(tmp_path / "s.yaml", "s.pgm", mode="raw"))


@pytest.mark.parametrize(
    ("values", "info"),
    [
        ({127: 50, 191: 25}, SpeedFilterInfo()),  # Nav2's example: 100 - value percent
        ({127: 50, 191: 75}, SpeedFilterInfo("percent", 0.0, 1.0)),  # the filter info's defaults: value percent
        ({127: 50, 191: 75}, SpeedFilterInfo("absolute", 0.0, 0.015)),  # m/s: 0.75 and 1.125
        ({127: 50, 191: 25}, SpeedFilterInfo("absolute", 1.5, -0.015)),  # 1.5 - 0.015 value m/s
    ],
)
def test_a_raw_speed_mask_with_its_filter_info_gives_the_depot_limits(
    tmp_path: Path, values: dict[int, int], info: SpeedFilterInfo
) -> None:
    _same_zones(speed_rules(BASE, _raw_speed_mask(tmp_path, values), 1.5, info=info), SPEED)


def test_a_negated_speed_mask_and_one_at_another_resolution_give_the_depot_limits(tmp_path: Path) -> None:
    px = depot_pixels("depot_speed.pgm")
    write_p5(tmp_path / "n.pgm", 255 - px)
    negated = load_ros_map(write_yaml(tmp_path / "n.yaml", "n.pgm", negate=1, **SPEED_YAML))
    _same_zones(speed_rules(BASE, negated, 1.5), SPEED)
    write_p5(tmp_path / "c.pgm", px[::2, ::2])
    coarse = load_ros_map(write_yaml(tmp_path / "c.yaml", "c.pgm", resolution=0.1, **SPEED_YAML))
    _same_zones(speed_rules(BASE, coarse, 1.5), SPEED, tolerance=0.1)


def test_limits_nav2_reads_as_no_limit_give_no_zone(tmp_path: Path) -> None:
    # 60 % of top speed stays; 100 - 100 = 0 % and a limit above the top speed are no limit
    mask = _raw_speed_mask(tmp_path, {127: 40, 191: 100})
    assert {r.max_speed for r in speed_rules(BASE, mask, 1.5)} == {0.9}
    fast = SpeedFilterInfo("absolute", 0.0, 0.1)  # 4 m/s and 10 m/s: above the top speed
    with pytest.raises(InvalidInput) as err:
        speed_rules(BASE, mask, 1.5, info=fast)
    assert err.value.expected is not None and "0 + 0.1 x value" in err.value.expected


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"type": "kmh"}, "speed_type"),
        ({"base": float("nan")}, "speed_base"),
        ({"multiplier": np.inf}, "speed_multiplier"),
    ],
)
def test_a_filter_info_out_of_range_is_refused_by_name(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        SpeedFilterInfo(**kwargs)
    assert err.value.field == field


def test_a_route_graph_with_multilinestring_edges_and_extra_properties_gives_the_same_roads() -> None:
    doc = depot_graph()
    for f in doc["features"]:
        if f["geometry"]["type"] == "LineString":
            f["geometry"] = {"type": "MultiLineString", "coordinates": [f["geometry"]["coordinates"]]}
            f["properties"] |= {"cost": 2.5, "overridable": False, "metadata": {"speed_limit": 0.5}}
        else:
            f["properties"] |= {"frame": "map", "metadata": {"dock": True}}
    _, want = nav2_site(BASE, graph=depot_graph())
    grid, got = nav2_site(BASE, graph=doc, options=Nav2Options())
    assert [(r.rule_id, r.kind, r.direction) for r in got.rules] == [
        (r.rule_id, r.kind, r.direction) for r in want.rules
    ]
    assert all(a.polygon.equals(b.polygon) for a, b in zip(got.rules, want.rules, strict=True))
    assert {r.kind for r in got.rules} <= {RuleKind.TWO_WAY_ROAD, RuleKind.ONE_WAY_ROAD} and len(got.rules) > 30
    assert len(grid.points_of_interest) > 10


def _one_way_depot_graph() -> Any:
    """The depot graph with one edge of each opposed pair left out: one-way roads only."""
    doc = depot_graph()
    seen: set[tuple[int, int]] = set()
    kept = []
    for f in doc["features"]:
        if f["geometry"]["type"] != "Point":
            a, b = f["properties"]["startid"], f["properties"]["endid"]
            if (b, a) in seen:
                continue
            seen.add((a, b))
        kept.append(f)
    return doc | {"features": kept}


def test_route_edges_run_from_their_start_node_to_their_end_node_whatever_their_drawn_coordinates() -> None:
    # an owner's tool drew every edge backwards with a bend and added a Polygon annotation:
    # nav2_route routes node to node, so the one-way roads keep their direction and corridors
    doc = _one_way_depot_graph()
    for f in doc["features"]:
        if f["geometry"]["type"] == "LineString":
            (x0, y0), (x1, y1) = f["geometry"]["coordinates"]
            f["geometry"]["coordinates"] = [[x1, y1], [(x0 + x1) / 2 + 3.0, (y0 + y1) / 2], [x0, y0]]
    area = {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 0]]]}
    doc["features"].append({"type": "Feature", "properties": {"name": "dock area"}, "geometry": area})
    _, want = nav2_site(BASE, graph=_one_way_depot_graph())
    _, got = nav2_site(BASE, graph=doc)
    assert len(want.rules) > 30 and {r.kind for r in want.rules} == {RuleKind.ONE_WAY_ROAD}

    def key(r: Rule) -> tuple[str, RuleKind, tuple[float, float] | None]:
        return r.rule_id, r.kind, r.direction

    assert [key(r) for r in got.rules] == [key(r) for r in want.rules]
    assert all(a.polygon.equals(b.polygon) for a, b in zip(got.rules, want.rules, strict=True))


def test_an_edge_without_geometry_and_a_node_without_a_position_are_refused_by_place() -> None:
    doc = depot_graph()
    edge = next(i for i, f in enumerate(doc["features"]) if f["geometry"]["type"] == "LineString")
    doc["features"][edge]["geometry"] = None
    with pytest.raises(InvalidInput) as err:
        nav2_site(BASE, graph=doc)
    assert err.value.field == f"features[{edge}].geometry.type"
    doc = depot_graph()
    doc["features"][0]["geometry"]["coordinates"] = ["x", 1]
    with pytest.raises(InvalidInput) as err:
        nav2_site(BASE, graph=doc)
    assert (
        err.value.field == "features[0].geometry.coordinates" and err.value.expected == "a position [x, y] of numbers"
    )
