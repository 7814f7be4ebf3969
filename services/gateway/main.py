"""``prefleet gateway``: the HTTP API on uvicorn."""

from __future__ import annotations

import argparse
import asyncio
import signal
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

import uvicorn

from services.gateway.app import create_app
from services.gateway.bus import GatewayBus
from services.gateway.config import GatewayConfig, Principal, load_config
from services.logs import setup_logging
from services.runtime import add_bus_arguments, bus_config, check_free, limits_of, log
from shared.errors import PrefleetError


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("gateway", help=help_text)
    add_bus_arguments(p, metrics=False)
    p.add_argument("--config", type=Path, default=None, help="token file (default: development tokens)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8080)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    cfg = bus_config(args)
    config = load_config(args.config)  # refuses unsafe production settings before anything starts
    limits = limits_of(args)
    check_free({"--port": [args.port]}, args.host)  # taken: one line now, not uvicorn's after the bus
    if config.mode == "development" and args.config is None:
        log.warning("gateway in development mode: development tokens are accepted")
    elif config.mode == "development":
        log.warning(
            'gateway in development mode (%s has no "mode": "production"): only its tokens are accepted,'
            " but neither their length nor who may read the file is checked",
            args.config,
        )
    bus = GatewayBus(cfg)  # before the server: a router it cannot reach ends the command with one line
    app = create_app(config, lambda: bus, limits)

    def stopping() -> None:  # the jobs exist once the application has started
        jobs = getattr(app.state, "style_jobs", None)
        if jobs is not None:
            jobs.stop_waiting()

    def reload() -> None:
        started = getattr(app.state, "bus", None)  # None: a signal before the application started
        app.state.config = reloaded(app.state.config, args.config, started.hub.recheck if started else lambda _: 0)

    server = Server(
        stopping,
        reload,
        uvicorn.Config(
            app,
            host=args.host,
            port=args.port,
            log_level=args.log_level.lower(),
            log_config=None,  # uvicorn's records go through the process's handler, in its --log-format
            access_log=False,
            loop="uvloop",  # compiled event loop and HTTP parser: a third less CPU per request than asyncio + h11
            http="httptools",
            timeout_graceful_shutdown=2,  # open event streams never end by themselves
        ),
    )
    server.run()
    return 0


def reloaded(
    old: GatewayConfig, path: Path | None, recheck: Callable[[Callable[[str], Principal | None]], int]
) -> GatewayConfig:
    """SIGHUP: the token file read again and checked as at start, or ``old`` when it cannot be.

    The new tokens count from the next request on; ``recheck`` ends the event streams of tokens
    removed or given another role. A file that is refused (unreadable, invalid, unsafe in
    production mode) or that changes the mode leaves the old tokens in force, with one error line.
    """
    if path is None:
        log.warning("gateway: SIGHUP: no token file to reload (development tokens)")
        return old
    try:
        new = load_config(path)
    except PrefleetError as exc:
        log.error("gateway: token file not reloaded, the old tokens stay: %s", exc.message)
        return old
    if new.mode != old.mode:
        log.error(
            "gateway: token file not reloaded, the old tokens stay: mode: expected %s (restart the gateway to"
            " change the mode), got %s",
            old.mode,
            new.mode,
        )
        return old
    before, after = dict(old.tokens), dict(new.tokens)
    changes = [f"added {p.name} ({p.role})" for t, p in after.items() if t not in before]
    changes += [f"removed {p.name}" for t, p in before.items() if t not in after]
    changes += [f"{p.name} is now {p.role}" for t, p in after.items() if t in before and before[t] != p]
    ended = recheck(new.lookup)
    log.info(
        "gateway: token file reloaded: %d tokens; %s; %d event streams ended",
        len(after),
        ", ".join(changes) or "no change",
        ended,
    )
    return new


class Server(uvicorn.Server):
    """uvicorn's server, which calls ``stopping`` before it stops (the requests that wait for a style
    job are answered then, for those still open after the graceful 2 s are cancelled into internal
    errors) and ``reload`` on SIGHUP."""

    def __init__(self, stopping: Callable[[], None], reload: Callable[[], None], config: uvicorn.Config) -> None:
        super().__init__(config)
        self.stopping, self.reload = stopping, reload

    async def serve(self, sockets: list[socket.socket] | None = None) -> None:
        asyncio.get_running_loop().add_signal_handler(signal.SIGHUP, self.reload)
        await super().serve(sockets)

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        self.stopping()
        await super().shutdown(sockets)
