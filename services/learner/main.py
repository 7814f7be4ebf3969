"""``prefleet learner``: hosts learning sessions and publishes robot paths."""

from __future__ import annotations

import argparse
import os
import threading
from collections.abc import Mapping
from typing import Any

from prometheus_client import CollectorRegistry

from services.bus.rpc import Server, routes
from services.learner.ports import CRASH_AFTER
from services.learner.service import LearnerService
from services.logs import setup_logging
from services.metrics import RequestMetrics, serve_metrics
from services.planner.dispatcher import CHUNK_TIMEOUT_S, WorkerPool
from services.runtime import Shutdown, add_bus_arguments, alive, bus_config, log, service_session
from shared import keys
from shared.contracts.log import EVENT_TYPES
from shared.errors import InvalidInput


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("learner", help=help_text)
    add_bus_arguments(p)
    p.add_argument(
        "--plan-timeout", type=float, default=CHUNK_TIMEOUT_S, help="seconds a planner worker may take per chunk"
    )
    p.add_argument("--threads", type=int, default=16, help="threads serving writes (answers, sessions, robots)")
    p.set_defaults(run=run)


def crash_hook(environ: Mapping[str, str]) -> str | None:
    """The event kind of the test-only :data:`~services.learner.ports.CRASH_AFTER` (None: unset).

    Only the learner's environment sets it (no request can); a learner with it set says so at start,
    since it kills itself after logging every such event (any close by any operator, say).

    Raises
    ------
    InvalidInput
        Naming the variable: a kind no event has (a typo would make a crash test wait in vain).
    """
    kind = environ.get(CRASH_AFTER) or None
    if kind is None:
        return None
    if kind not in EVENT_TYPES:
        raise InvalidInput(CRASH_AFTER, "an event kind: " + ", ".join(EVENT_TYPES), kind)
    log.warning(
        "%s=%s: a hook for crash tests; this learner kills itself after logging every %s event", CRASH_AFTER, kind, kind
    )
    return kind


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    crash_after = crash_hook(os.environ)
    cfg = bus_config(args)
    shutdown = Shutdown()
    registry = CollectorRegistry()
    serve_metrics(registry, args.metrics_port, args.metrics_host)
    service: LearnerService | None = None

    def router_back() -> None:  # announcements sent while the router was away were missed
        if service is not None:
            log.info("catching up on the spec versions written while the router was away")
            service.replans.catch_up()

    with (
        service_session(cfg, on_return=router_back) as session,
        WorkerPool(session, cfg.site, timeout_s=args.plan_timeout, registry=registry) as pool,
    ):
        service = LearnerService(
            session,
            cfg.site,
            pool,
            timeout_s=cfg.timeout_s,
            user=cfg.user,
            registry_=registry,
            crash_after=crash_after,
        )
        service.recover()
        announcements = session.declare_subscriber(keys.spec_versions_all(cfg.site), service.on_spec_version)
        service.replans.catch_up()  # after subscribing: a version is announced to it or read by the catch-up
        try:
            metrics = RequestMetrics("learner", registry)
            # Writes mostly wait for planner workers (the GIL is free meanwhile); each session has
            # its own lock, so many threads let many sessions be answered at once, and reads
            # (status, queries, robots' current paths) have threads of their own.
            server = Server(
                session,
                routes(cfg.site, service.handlers()),
                name="learner",
                threads=args.threads,
                read_threads=4,
                metrics=metrics,
            )
            with server, alive(session, cfg.site, "learner", "main"):
                log.info("learner ready on site %s", cfg.site)
                threading.Thread(target=service.resume, args=(shutdown.event,), name="releases", daemon=True).start()
                threading.Thread(target=service.sessions.heal, name="heal", daemon=True).start()
                shutdown.wait()
        finally:
            service.stop.set()  # re-plans waiting for a planner give up
            announcements.undeclare()  # type: ignore[no-untyped-call]
    return 0
