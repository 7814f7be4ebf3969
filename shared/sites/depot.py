"""The Nav2 depot site (real data bundled in ``shared/sites/data/depot``, see its SOURCE.md).

Map from ``depot.yaml``; rules from its keep-out mask, speed mask and route graph (see
:mod:`shared.sites.nav2`); points of interest at the route graph's nodes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from shared.maps.grid import OccupancyGrid, PointOfInterest
from shared.maps.ros import load_ros_map
from shared.rules.model import Spec
from shared.sites.nav2 import keepout_rules, route_graph_rules, speed_rules
from shared.sites.site import Site, random_task_pairs, tasks_between

DEPOT_DIR = Path(__file__).parent / "data" / "depot"


def depot_site(
    *,
    directory: Path = DEPOT_DIR,
    top_speed_mps: float = 1.5,
    lane_width_m: float = 1.0,
    with_routes: bool = True,
    n_tasks: int = 12,
    seed: int = 7,
    footprint_radius_m: float = 0.3,
) -> Site:
    """Load the depot map with its rules; POIs are the route nodes the robot can stand on."""
    base = load_ros_map(directory / "depot.yaml", name="depot")
    rules = keepout_rules(base, load_ros_map(directory / "depot_keepout.yaml"))
    rules += speed_rules(base, load_ros_map(directory / "depot_speed.yaml"), top_speed_mps)
    graph_doc = json.loads((directory / "depot_graph.geojson").read_text(encoding="utf-8"))
    if with_routes:
        rules += route_graph_rules(graph_doc, lane_width_m)
    blocked = base.inflated_blocked_mask(footprint_radius_m)
    pois = []
    for f in graph_doc["features"]:
        if f["geometry"]["type"] == "Point":
            x, y = f["geometry"]["coordinates"][:2]
            row, col = base.world_to_cell(x, y)
            if 0 <= row < base.rows and 0 <= col < base.cols and not blocked[row, col]:
                pois.append(PointOfInterest(f"node-{f['properties']['id']}", float(x), float(y), "route-node"))
    grid = OccupancyGrid(base.cells, base.resolution, base.origin, tuple(pois), name="depot")
    spec = Spec(tuple(rules), name="depot-nav2")
    pairs = random_task_pairs(grid, n_tasks, np.random.default_rng(seed))
    return Site(grid, spec, tasks_between(grid, pairs))
