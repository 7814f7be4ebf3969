"""What every service process shares: bus arguments, its session and liveliness token, shutdown."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

import zenoh

from services.bus.config import BusConfig
from shared import keys

log = logging.getLogger("prefleet")


def add_bus_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--site", default="default", help="site id, the site segment of every key")
    p.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="Zenoh router to connect to (repeatable; default tcp/127.0.0.1:7447)",
    )
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT", help="Zenoh endpoint to listen on")
    p.add_argument("--mode", default="client", choices=("client", "peer", "router"))
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for a reply")
    p.add_argument("--metrics-port", type=int, default=0, help="serve Prometheus metrics on this port (0: off)")
    p.add_argument("--log-level", default="INFO")


def bus_config(args: argparse.Namespace) -> BusConfig:
    connect = tuple(args.connect) if args.connect else ("tcp/127.0.0.1:7447",)
    return BusConfig(site=args.site, mode=args.mode, connect=connect, listen=tuple(args.listen), timeout_s=args.timeout)


def setup_logging(level: str) -> None:
    logging.basicConfig(level=level.upper(), format="%(asctime)s %(name)s %(levelname)s %(message)s")


@contextmanager
def service_session(cfg: BusConfig) -> Iterator[zenoh.Session]:
    """The process's one Zenoh session."""
    with zenoh.open(cfg.zenoh_config()) as session:
        yield session


@contextmanager
def alive(session: zenoh.Session, site: str, service: str, instance: str) -> Iterator[None]:
    """The liveliness token saying ``service/instance`` serves; declare it once serving."""
    token = session.liveliness().declare_token(keys.alive(site, service, instance))
    try:
        yield
    finally:
        token.undeclare()  # type: ignore[no-untyped-call]


class Shutdown:
    """Set on SIGTERM or SIGINT; ``wait()`` blocks the main thread until then."""

    def __init__(self) -> None:
        self.event = threading.Event()
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, self._on_signal)
        parent = os.environ.get("PREFLEET_PARENT_PID")
        if parent and parent.isdigit():
            threading.Thread(target=self._watch_parent, args=(int(parent),), daemon=True).start()

    def _watch_parent(self, parent: int) -> None:
        """A process started by ``prefleet up`` stops when ``up`` is gone (killed), leaving no orphan."""
        while not self.event.wait(1.0):
            if os.getppid() != parent:
                log.warning("parent process %d is gone: shutting down", parent)
                self.event.set()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        log.info("signal %d: shutting down", signum)
        self.event.set()

    def wait(self) -> None:
        while not self.event.wait(0.5):
            pass
