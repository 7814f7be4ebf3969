"""``prefleet planner``: one planner worker process."""

from __future__ import annotations

import argparse
import os
import socket
from typing import Any

from prometheus_client import CollectorRegistry

from services.bus.rpc import BusClient, Server, routes
from services.logs import setup_logging
from services.metrics import RequestMetrics, serve_metrics
from services.planner.cache import PlannerCache
from services.planner.worker import PlannerOps, Prewarm, StyleJobOwners, store_fetchers
from services.runtime import Shutdown, add_bus_arguments, alive, bus_config, log, service_session
from shared import keys


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("planner", help=help_text)
    add_bus_arguments(p)
    p.add_argument("--id", dest="worker_id", default=None, help="worker id (default: host-pid)")
    p.add_argument("--cache-mb", type=int, default=1024, help="memory budget of the motion-graph cache")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    cfg = bus_config(args)
    worker_id = keys.check_id("--id", args.worker_id or f"{socket.gethostname()}-{os.getpid()}")
    shutdown = Shutdown()
    registry = CollectorRegistry()
    serve_metrics(registry, args.metrics_port, args.metrics_host)
    with service_session(cfg) as session:
        cache = PlannerCache(
            *store_fetchers(BusClient(session, cfg.site, cfg.timeout_s, user=cfg.user)), max_bytes=args.cache_mb * 2**20
        )
        handlers = PlannerOps(cache, registry, StyleJobOwners(session, cfg.site).watch).handlers()
        metrics = RequestMetrics("planner", registry)
        server = Server(session, routes(cfg.site, handlers, worker_id), name="planner", threads=1, metrics=metrics)
        with Prewarm(cache) as prewarm, server:
            announcements = session.declare_subscriber(keys.spec_versions_all(cfg.site), prewarm.on_announcement)
            try:
                with alive(session, cfg.site, "planner", worker_id):
                    log.info("planner %s ready on site %s", worker_id, cfg.site)
                    shutdown.wait()
            finally:
                announcements.undeclare()  # type: ignore[no-untyped-call]
    return 0
