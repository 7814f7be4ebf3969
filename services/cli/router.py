"""``prefleet router``: a Zenoh router for a multi-host fleet (or zenohd with a generated router.json5).

With ``--secrets DIR`` (made by ``prefleet secrets init``) the router accepts mutual-TLS links
with a password login only and enforces the access rules of each bus user; without it, only
a plain router on this machine's loopback is allowed (``--listen tcp/127.0.0.1:PORT``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import zenoh

from services.bus import security
from services.bus.config import BusConfig
from services.runtime import Shutdown, checked_credentials, log, setup_logging
from shared.errors import InvalidInput


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("router", help=help_text)
    p.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="endpoint to listen on (repeatable; default tls/0.0.0.0:7447 with --secrets)",
    )
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", help="another router to peer with")
    p.add_argument("--secrets", type=Path, default=None, metavar="DIR", help="the bus secrets (prefleet secrets init)")
    p.add_argument("--config", type=Path, default=None, help="a Zenoh JSON5 configuration file instead")
    p.add_argument("--log-level", default="INFO")
    p.set_defaults(run=run)


def router_bus(args: argparse.Namespace) -> BusConfig:
    """The router's configuration from ``--secrets`` (site and robot groups from its bus.json)."""
    if args.secrets is None:
        if not args.listen:
            raise InvalidInput("--secrets", "the bus secrets folder (or --config, or a loopback --listen)", None)
        return BusConfig(mode="router", connect=tuple(args.connect), listen=tuple(args.listen))
    store = security.Secrets(args.secrets)
    manifest = store.manifest()
    site = str(manifest.get("site", ""))
    return BusConfig(
        site=site,
        mode="router",
        connect=tuple(args.connect),
        listen=tuple(args.listen or ["tls/0.0.0.0:7447"]),
        credentials=checked_credentials(store.credentials_file(security.ROUTER_USER)),
        router_auth=store.router_auth(site, security.robot_groups_of(manifest)),
    )


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    shutdown = Shutdown()
    if args.config is not None:
        conf = zenoh.Config.from_file(str(args.config))
        where = str(args.config)
    else:
        cfg = router_bus(args)
        conf, where = cfg.zenoh_config(), ", ".join(cfg.listen)
    with zenoh.open(conf):
        log.info("router up: listening on %s", where)
        shutdown.wait()
    return 0
