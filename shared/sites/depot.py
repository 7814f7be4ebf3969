"""The Nav2 depot site (real data bundled in ``shared/sites/data/depot``, see its SOURCE.md).

Map from ``depot.yaml``; rules from its keep-out mask, speed mask and route graph (see
:mod:`shared.sites.nav2`); points of interest at the route graph's nodes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from shared.maps.ros import load_ros_map
from shared.rules.model import Spec
from shared.sites.nav2 import Nav2Options, nav2_site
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
    graph_doc = json.loads((directory / "depot_graph.geojson").read_text(encoding="utf-8"))
    options = Nav2Options(lane_width_m=lane_width_m, top_speed_mps=top_speed_mps, footprint_radius_m=footprint_radius_m)
    grid, spec = nav2_site(
        base,
        keepout=load_ros_map(directory / "depot_keepout.yaml"),
        speed=load_ros_map(directory / "depot_speed.yaml"),
        graph=graph_doc,
        options=options,
        name="depot-nav2",
    )
    if not with_routes:
        spec = Spec(tuple(r for r in spec.rules if r.kind.value not in ("one_way_road", "two_way_road")), spec.name)
    pairs = random_task_pairs(grid, n_tasks, np.random.default_rng(seed))
    return Site(grid, spec, tasks_between(grid, pairs))
