"""``prefleet gateway``: the HTTP API on uvicorn."""

from __future__ import annotations

import argparse
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

import uvicorn

from services.gateway.app import create_app
from services.gateway.bus import GatewayBus
from services.gateway.config import load_config
from services.logs import setup_logging
from services.runtime import add_bus_arguments, bus_config, check_free, limits_of, log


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

    server = Server(
        stopping,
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


class Server(uvicorn.Server):
    """uvicorn's server, which calls ``stopping`` before it stops: the requests that wait for a style
    job are answered then, for those still open after the graceful 2 s are cancelled into internal errors."""

    def __init__(self, stopping: Callable[[], None], config: uvicorn.Config) -> None:
        super().__init__(config)
        self.stopping = stopping

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        self.stopping()
        await super().shutdown(sockets)
