"""``prefleet import map|nav2``: a site's own files into the fleet's spec_store.

``import nav2`` converts a Nav2 site (map, keep-out mask, speed mask, route graph) with the same
code as ``POST /imports/nav2``; ``import map`` stores a map (and optionally its GeoJSON rules).
Both take the site's lattice. ``--dry-run`` converts and reports without a fleet.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path
from typing import Any

from services.bus.rpc import BusClient
from services.cli.lattice_args import add_lattice_arguments, lattice_from_args
from services.logs import setup_logging
from services.runtime import add_bus_arguments, bus_config, service_session
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg, LatticeSettings
from shared.errors import Conflict, FormatError
from shared.keys import check_id
from shared.maps.grid import OccupancyGrid
from shared.maps.ros import load_ros_map
from shared.rules.constraints import constraints_of
from shared.rules.geojson import spec_to_geojson
from shared.rules.model import Spec
from shared.sites.files import load_map, load_spec
from shared.sites.nav2 import TWO_WAY, Nav2Options, SpeedFilterInfo, nav2_site
from shared.sites.nav2_masks import SPEED_TYPES


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("import", help=help_text)
    kinds = p.add_subparsers(dest="kind", required=True)
    nav2 = kinds.add_parser("nav2", help="a Nav2 site: map, keep-out and speed masks, route graph")
    nav2.add_argument("--map", type=Path, required=True, help="the map's map_server YAML")
    nav2.add_argument("--keepout", type=Path, help="KeepoutFilter mask YAML")
    nav2.add_argument("--speed", type=Path, help="SpeedFilter mask YAML")
    nav2.add_argument("--graph", type=Path, help="Route Server graph (GeoJSON)")
    nav2.add_argument("--lane-width", type=float, default=1.0, help="width of one route lane, metres")
    nav2.add_argument("--two-way", choices=TWO_WAY, default="road", help="two-way routes as one road or two lanes")
    nav2.add_argument("--top-speed", type=float, default=1.5, help="the robot's top speed (speed-mask percentages)")
    nav2.add_argument(
        "--speed-type",
        choices=SPEED_TYPES,
        default="percent",
        help="speed mask filter info type (1 percent, 2 m/s)",
    )
    nav2.add_argument("--speed-base", type=float, default=100.0, help="the speed mask's filter info base")
    nav2.add_argument("--speed-multiplier", type=float, default=-1.0, help="the speed mask's filter info multiplier")
    nav2.add_argument("--spec-id", default=None, help="id of the new specification (default: the map's name)")
    _common(nav2)
    nav2.set_defaults(run=run_nav2)
    plain = kinds.add_parser("map", help="a ROS map_server YAML or MovingAI .map, with optional GeoJSON rules")
    plain.add_argument("--map", type=Path, required=True)
    plain.add_argument("--spec", type=Path, help="GeoJSON rules: creates a specification on the map")
    plain.add_argument("--spec-id", default=None, help="id of that specification (default: the map's name)")
    plain.add_argument("--resolution", type=float, default=1.0, help="metres per cell of a MovingAI map")
    _common(plain)
    plain.set_defaults(run=run_map)


def _common(p: argparse.ArgumentParser) -> None:
    add_bus_arguments(p, metrics=False)
    add_lattice_arguments(p)
    p.add_argument("--dry-run", action="store_true", help="convert and report, store nothing (no fleet needed)")


def _graph_doc(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(str(path), "file", "a readable UTF-8 GeoJSON file", str(exc)) from None
    except json.JSONDecodeError as exc:
        raise FormatError(str(path), f"line {exc.lineno} column {exc.colno}", "valid JSON", exc.msg) from None


def run_nav2(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    info = SpeedFilterInfo(args.speed_type, args.speed_base, args.speed_multiplier)
    options = Nav2Options(args.lane_width, args.two_way, args.top_speed, args.footprint or 0.3, info)
    base = load_ros_map(args.map)
    grid, spec = nav2_site(
        base,
        keepout=load_ros_map(args.keepout) if args.keepout else None,
        speed=load_ros_map(args.speed) if args.speed else None,
        graph=_graph_doc(args.graph) if args.graph else None,
        options=options,
        name=args.spec_id or base.name,
        speed_field="--speed",
    )
    return _store(args, grid, spec)


def run_map(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    grid = load_map(args.map, resolution=args.resolution)
    spec = load_spec(args.spec, grid) if args.spec else None
    return _store(args, grid, spec)


def _store(args: argparse.Namespace, grid: OccupancyGrid, spec: Spec | None) -> int:
    lattice: LatticeSettings | None = lattice_from_args(args)
    spec_id = check_id("--spec-id", args.spec_id or grid.name) if spec is not None else None
    kinds = Counter(r.kind.value for r in spec.rules) if spec is not None else Counter()
    pois = len(grid.points_of_interest)
    print(f"map {grid.name}: {grid.cols} x {grid.rows} cells of {grid.resolution} m, {pois} points of interest")
    if spec is not None:
        listed = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in sorted(kinds.items())) or "none"
        print(f"spec {spec_id}: {len(spec.rules)} rules ({listed}), {len(constraints_of(spec))} constraints")
    if args.dry_run:
        return 0
    cfg = bus_config(args)
    with service_session(cfg) as session:
        call = BusClient(session, args.site, args.timeout, user=cfg.user)
        try:
            stored = call(ops.MAP_PUT, st.MapPut(map=GridMsg.of(grid), lattice=lattice))
        except Conflict as exc:  # a map stored already keeps its lattice; the new spec takes the one given
            if spec is None or exc.field != "lattice":
                raise
            stored = call(ops.MAP_PUT, st.MapPut(map=GridMsg.of(grid)))
        if stored.created:
            print(f"stored map {stored.map_hash} (new), lattice step {stored.lattice.step_m} m")
        else:  # the same cells were stored before: the stored map keeps its name and lattice
            print(
                f"map {stored.map_hash} is stored already as {stored.name} (known), lattice step"
                f" {stored.lattice.step_m} m"
            )
        if spec is not None and spec_id is not None:
            v = call(
                ops.SPEC_CREATE,
                st.SpecCreate(
                    spec_id=spec_id,
                    map_hash=stored.map_hash,
                    geojson=spec_to_geojson(spec),
                    author="prefleet import",
                    message=f"imported from {args.map.name}",
                    lattice=lattice,
                ),
            )
            where = f"lattice step {v.lattice.step_m} m"
            print(f"created spec {v.spec_id} version {v.version} ({where}): open it in the terminal under Map & rules")
    return 0
