"""Nav2 conventions for traffic rules, converted to prefleet rules.

* A mask is read as Nav2's costmap filters read it, by map-frame position: it may have its own
  size, resolution and origin; map cells off the mask have no mask value.
* KeepoutFilter mask: cells occupied in the mask but free in the base map are keep-out
  areas -> ``avoid_zone`` rules, one per 4-connected area.
* SpeedFilter mask (``mode: scale``; its filter info's type, base and multiplier, by default
  type 1 with base 100 and multiplier -1): a mask value ``m`` in 1..100 limits speed to
  ``base + multiplier m``, percent of the robot's top speed (type 1) or m/s (type 2) ->
  ``speed_limit_zone`` rules, one per connected area of equal value. 0, unknown, a limit of 0 or
  below, or one that does not slow the robot (100 % and more, or the top speed and more) is no limit.
* Route Server graph (GeoJSON Points with ``id``; LineString/MultiLineString edges with
  ``startid``/``endid``): an edge pair in both directions becomes a ``two_way_road``, a single
  directed edge a ``one_way_road``, each a corridor of ``lane_width_m`` around the straight
  segment from its start node to its end node (nav2_route does not use an edge's coordinates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from shapely.geometry import LineString, Polygon

from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid, PointOfInterest
from shared.rules.model import Rule, RuleKind, Spec
from shared.sites.nav2_masks import SpeedFilterInfo, keepout_rules, speed_rules

TwoWay = Literal["road", "lanes"]
TWO_WAY: tuple[TwoWay, ...] = ("road", "lanes")

__all__ = [
    "TWO_WAY",
    "Nav2Options",
    "SpeedFilterInfo",
    "keepout_rules",
    "nav2_site",
    "route_graph_rules",
    "speed_rules",
]


def _is_id(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _node_positions(features: list[Any]) -> dict[int, tuple[float, float]]:
    """Each route node's (x, y): the Point features with an integer ``id``."""
    nodes: dict[int, tuple[float, float]] = {}
    for i, f in enumerate(features):
        geom = f.get("geometry") if isinstance(f, dict) else None
        props = f.get("properties") if isinstance(f, dict) else None
        if not isinstance(geom, dict) or geom.get("type") != "Point" or not isinstance(props, dict):
            continue
        if not _is_id(props.get("id")):
            continue
        c = geom.get("coordinates")
        if not isinstance(c, list) or len(c) < 2 or not all(_is_number(v) for v in c[:2]):
            raise InvalidInput(f"features[{i}].geometry.coordinates", "a position [x, y] of numbers", c)
        nodes[props["id"]] = (float(c[0]), float(c[1]))
    return nodes


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def route_graph_rules(
    doc: Any, lane_width_m: float = 1.0, prefix: str = "lane", two_way: TwoWay = "road"
) -> list[Rule]:
    """Roads from a Nav2 Route Server graph (see the module docstring).

    ``two_way``: a pair of opposed edges becomes one ``two_way_road`` of width ``2 lane_width_m``
    (``road``; its constraints split it into two keep-right lanes) or two ``one_way_road`` rules
    of width ``lane_width_m``, each offset to the right of its direction of travel (``lanes``).
    """
    if two_way not in TWO_WAY:
        raise InvalidInput("two_way", "one of " + ", ".join(TWO_WAY), two_way)
    if not (math.isfinite(lane_width_m) and 0.1 <= lane_width_m <= 20):
        raise InvalidInput("lane_width_m", "a lane width in metres between 0.1 and 20", lane_width_m)
    if not isinstance(doc, dict) or not isinstance(doc.get("features"), list):
        raise InvalidInput("features", "a GeoJSON FeatureCollection of route nodes and edges")
    nodes = _node_positions(doc["features"])
    directed: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for i, f in enumerate(doc["features"]):
        geom = f.get("geometry") if isinstance(f, dict) else None
        kind = geom.get("type") if isinstance(geom, dict) else None
        if kind == "Point" or (isinstance(kind, str) and kind not in ("LineString", "MultiLineString")):
            continue  # a node, or a feature of another geometry: no part of a route graph (Nav2 skips it too)
        if kind is None:
            raise InvalidInput(f"features[{i}].geometry.type", "Point, LineString or MultiLineString")
        props = f.get("properties") if isinstance(f, dict) else None
        if not isinstance(props, dict) or not _is_id(props.get("startid")) or not _is_id(props.get("endid")):
            raise InvalidInput(f"features[{i}].properties", "integer startid and endid of a route edge")
        for end in ("startid", "endid"):
            if props[end] not in nodes:
                raise InvalidInput(
                    f"features[{i}].properties.{end}", "the id of a route node (a Point feature)", props[end]
                )
        # straight from its start node to its end node, as nav2_route routes it: the edge's own
        # coordinates are not used (drawn the other way round, they would turn a one-way road)
        directed[(props["startid"], props["endid"])] = [nodes[props["startid"]], nodes[props["endid"]]]
    rules: list[Rule] = []
    done: set[tuple[int, int]] = set()
    for (a, b), coords in sorted(directed.items()):
        if (a, b) in done:
            continue
        both = (b, a) in directed
        done.update({(a, b), (b, a)})
        (x0, y0), (x1, y1) = coords[0], coords[-1]
        norm = math.hypot(x1 - x0, y1 - y0)
        if norm < 1e-6:
            continue
        corridor = LineString(coords).buffer(lane_width_m / 2, cap_style="flat")
        if not isinstance(corridor, Polygon) or corridor.is_empty:
            continue
        if both and two_way == "lanes":
            rules.extend(_keep_right_lanes(coords, a, b, lane_width_m, prefix))
            continue
        kind = RuleKind.TWO_WAY_ROAD if both else RuleKind.ONE_WAY_ROAD
        width = 2 * lane_width_m if both else lane_width_m
        if both:
            corridor = LineString(coords).buffer(width / 2, cap_style="flat")
        rules.append(
            Rule(
                f"{prefix}-{a}-{b}",
                kind,
                corridor,
                ((x1 - x0) / norm, (y1 - y0) / norm),
                name=f"Route {a}{'<->' if both else '->'}{b}",
            )
        )
    return rules


def _keep_right_lanes(coords: list[tuple[float, float]], a: int, b: int, width: float, prefix: str) -> list[Rule]:
    """Two one-way lanes of ``width`` metres, each on the right of its direction of travel."""
    out = []
    for s_id, e_id, line in ((a, b, coords), (b, a, coords[::-1])):
        centre = LineString(line).offset_curve(-width / 2)  # negative distance: the right-hand side
        lane = centre.buffer(width / 2, cap_style="flat") if isinstance(centre, LineString) else Polygon()
        if not isinstance(lane, Polygon) or lane.is_empty:
            continue
        (x0, y0), (x1, y1) = line[0], line[-1]
        norm = math.hypot(x1 - x0, y1 - y0)
        out.append(
            Rule(
                f"{prefix}-{s_id}-{e_id}",
                RuleKind.ONE_WAY_ROAD,
                lane,
                ((x1 - x0) / norm, (y1 - y0) / norm),
                name=f"Route {s_id}->{e_id} (keep right)",
            )
        )
    return out


def route_nodes(grid: OccupancyGrid, doc: Any, footprint_radius_m: float) -> tuple[PointOfInterest, ...]:
    """Points of interest at the route graph's nodes where the robot can stand."""
    if not isinstance(doc, dict) or not isinstance(doc.get("features"), list):
        raise InvalidInput("features", "a GeoJSON FeatureCollection of route nodes and edges")
    blocked = grid.inflated_blocked_mask(footprint_radius_m)
    pois = []
    for i, f in enumerate(doc["features"]):
        geom = f.get("geometry") if isinstance(f, dict) else None
        if not isinstance(geom, dict) or geom.get("type") != "Point":
            continue
        c = geom.get("coordinates")
        if not isinstance(c, list) or len(c) < 2 or not all(isinstance(v, int | float) for v in c[:2]):
            raise InvalidInput(f"features[{i}].geometry.coordinates", "a position [x, y] of numbers", c)
        x, y = float(c[0]), float(c[1])
        props = f.get("properties") if isinstance(f.get("properties"), dict) else {}
        name = f"node-{props.get('id', i)}"
        row, col = grid.world_to_cell(x, y)
        if 0 <= row < grid.rows and 0 <= col < grid.cols and not blocked[row, col]:
            pois.append(PointOfInterest(name, x, y, "route-node"))
    return tuple(pois)


@dataclass(frozen=True)
class Nav2Options:
    """How Nav2 files become prefleet rules.

    Attributes
    ----------
    lane_width_m:
        Width of one route lane (metres).
    two_way:
        ``road``: one two-way road per pair of opposed route edges; ``lanes``: two keep-right
        one-way lanes.
    top_speed_mps:
        The robot's top speed; a speed mask's percentages are of it.
    footprint_radius_m:
        Route nodes closer than this to an obstacle are not offered as points of interest.
    speed_filter:
        The speed mask's filter info (type, base, multiplier).
    """

    lane_width_m: float = 1.0
    two_way: TwoWay = "road"
    top_speed_mps: float = 1.5
    footprint_radius_m: float = 0.3
    speed_filter: SpeedFilterInfo = field(default_factory=SpeedFilterInfo)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.top_speed_mps) and 0 < self.top_speed_mps <= 20):
            raise InvalidInput("top_speed_mps", "a top speed in m/s in (0, 20]", self.top_speed_mps)
        if not (math.isfinite(self.footprint_radius_m) and 0 <= self.footprint_radius_m <= 10):
            raise InvalidInput("footprint_radius_m", "a radius in metres in [0, 10]", self.footprint_radius_m)
        if self.two_way not in TWO_WAY:
            raise InvalidInput("two_way", "one of " + ", ".join(TWO_WAY), self.two_way)


def nav2_site(
    base: OccupancyGrid,
    *,
    keepout: OccupancyGrid | None = None,
    speed: OccupancyGrid | None = None,
    graph: Any = None,
    options: Nav2Options = Nav2Options(),
    name: str = "nav2",
    speed_field: str = "speed",
) -> tuple[OccupancyGrid, Spec]:
    """A Nav2 site as prefleet sees it: the map with the route nodes as points of interest, and
    the rules of its keep-out mask, speed mask and route graph (each optional). A speed mask
    that gives no speed zone is refused on ``speed_field`` (:func:`speed_rules`)."""
    rules: list[Rule] = []
    if keepout is not None:
        rules += keepout_rules(base, keepout)
    if speed is not None:
        rules += speed_rules(base, speed, options.top_speed_mps, field=speed_field, info=options.speed_filter)
    pois: tuple[PointOfInterest, ...] = ()
    if graph is not None:
        rules += route_graph_rules(graph, options.lane_width_m, two_way=options.two_way)
        pois = route_nodes(base, graph, options.footprint_radius_m)
    grid = OccupancyGrid(base.cells, base.resolution, base.origin, pois, name=base.name)
    return grid, Spec(tuple(rules), name=name)
