"""``prefleet planner``: one planner worker process."""

from __future__ import annotations

import argparse
import os
import socket
from typing import Any

from prometheus_client import CollectorRegistry

from services.bus.rpc import Server, request
from services.metrics import RequestMetrics, serve_metrics
from services.planner.worker import PlanHandler, PlannerCache
from services.runtime import Shutdown, add_bus_arguments, bus_config, log, service_session, setup_logging
from shared import keys
from shared.lattice import LatticeConfig
from shared.maps.grid import OccupancyGrid
from shared.rules.geojson import spec_from_geojson
from shared.rules.model import Spec
from shared.wire import grid_from_wire


def add_parser(sub: Any) -> None:
    p = sub.add_parser("planner", help="run one planner worker")
    add_bus_arguments(p)
    p.add_argument("--id", dest="worker_id", default=None, help="worker id (default: host-pid)")
    p.add_argument("--cache-mb", type=int, default=1024, help="memory budget of the motion-graph cache")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    cfg = bus_config(args)
    worker_id = keys.check_id("--id", args.worker_id or f"{socket.gethostname()}-{os.getpid()}")
    shutdown = Shutdown()
    registry = CollectorRegistry()
    serve_metrics(registry, args.metrics_port)
    with service_session(cfg, "planner", worker_id) as session:

        def fetch(map_hash: str, spec_id: str, version: int) -> tuple[OccupancyGrid, Spec]:
            grid = grid_from_wire(
                request(session, keys.store(cfg.site, "map/get"), {"map_hash": map_hash}, timeout=cfg.timeout_s)["map"]
            )
            v = request(
                session,
                keys.store(cfg.site, "spec/get"),
                {"spec_id": spec_id, "version": version},
                timeout=cfg.timeout_s,
            )["version"]
            return grid, spec_from_geojson(v["geojson"])

        cache = PlannerCache(fetch, max_bytes=args.cache_mb * 2**20, lattice=LatticeConfig())
        handler = PlanHandler(cache, registry)
        metrics = RequestMetrics("planner", registry)
        with Server(
            session, {keys.planner_plan(cfg.site, worker_id): handler}, name="planner", threads=1, metrics=metrics
        ):
            log.info("planner %s ready on site %s", worker_id, cfg.site)
            shutdown.wait()
    return 0
