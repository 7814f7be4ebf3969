"""``prefleet spec-store``: the system of record on the bus."""

from __future__ import annotations

import argparse
import sqlite3
from pathlib import Path
from typing import Any

from prometheus_client import CollectorRegistry

from services.bus.rpc import Server, routes
from services.logs import setup_logging
from services.metrics import RequestMetrics, serve_metrics
from services.runtime import (
    Shutdown,
    add_bus_arguments,
    alive,
    bus_config,
    hold_folder,
    limits_of,
    log,
    service_session,
)
from services.spec_store.repository import DATABASE, SqliteRepository, refuse_newer, schema_version_of
from services.spec_store.service import SpecStoreService
from shared.errors import InvalidInput


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("spec-store", help=help_text)
    add_bus_arguments(p)
    p.add_argument("--data-dir", type=Path, default=Path("data"), help="folder of the SQLite file")
    p.set_defaults(run=run)


def check_database(folder: Path) -> None:
    """Refuse, naming ``--data-dir``, a database in ``folder`` that a newer prefleet wrote or that
    is no SQLite database; reads its header only (no file there is no error)."""
    path = folder / DATABASE
    try:
        found = schema_version_of(path)
    except sqlite3.Error as exc:
        raise InvalidInput(
            "--data-dir", f"a folder whose {DATABASE} is a prefleet database ({exc})", str(folder)
        ) from None
    refuse_newer(found or 0, path, "--data-dir")


def open_repository(folder: Path) -> SqliteRepository:
    """The database in ``folder``; one that cannot be opened or migrated, or that a newer prefleet
    wrote, is refused naming ``--data-dir``."""
    check_database(folder)
    try:
        return SqliteRepository(folder / DATABASE)
    except (OSError, sqlite3.Error) as exc:
        expected = f"a folder this process can write, for {DATABASE} and its -wal and -shm files ({exc})"
        raise InvalidInput("--data-dir", expected, str(folder)) from None


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    cfg = bus_config(args)
    shutdown = Shutdown()
    hold_folder(args.data_dir, "--data-dir", "spec_store")  # one spec_store per database
    repo = open_repository(args.data_dir)
    registry = CollectorRegistry()
    metrics = RequestMetrics("spec_store", registry)
    serve_metrics(registry, args.metrics_port, args.metrics_host)
    try:
        with service_session(cfg) as session:
            service = SpecStoreService(repo, session, cfg.site, registry, limits_of(args))
            server = Server(
                session,
                routes(cfg.site, service.handlers()),
                name="spec_store",
                threads=2,
                read_threads=2,
                metrics=metrics,
            )
            with server, alive(session, cfg.site, "spec_store", "main"):
                log.info("spec_store ready: %s, site %s", repo.path, cfg.site)
                shutdown.wait()
    finally:
        repo.close()
    return 0
