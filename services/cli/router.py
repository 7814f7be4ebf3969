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
from services.bus.config import LOOPBACK_HOSTS, BusConfig
from services.logs import add_log_arguments, setup_logging
from services.runtime import Shutdown, checked_credentials, log
from shared.errors import InvalidInput


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("router", help=help_text)
    p.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="endpoint to listen on (repeatable; with --secrets, default: the folder's, from secrets init --listen)",
    )
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", help="another router to peer with")
    p.add_argument("--secrets", type=Path, default=None, metavar="DIR", help="the bus secrets (prefleet secrets init)")
    p.add_argument("--config", type=Path, default=None, help="a Zenoh JSON5 configuration file instead")
    add_log_arguments(p)
    p.set_defaults(run=run)


def router_bus(args: argparse.Namespace) -> BusConfig:
    """The router's configuration from ``--secrets`` (site and robot groups from its bus.json)."""
    if args.secrets is None:
        if not args.listen:
            raise InvalidInput("--secrets", "the bus secrets folder (or --config, or a loopback --listen)", None)
        off = [ep for ep in args.listen if not ep.partition("/")[2].startswith(LOOPBACK_HOSTS)]
        if off:
            expected = "the bus secrets folder to listen off this machine (without it: a loopback --listen only)"
            raise InvalidInput("--secrets", expected, off[0])
        return BusConfig(mode="router", connect=tuple(args.connect), listen=tuple(args.listen))
    store = security.Secrets(args.secrets)
    manifest = store.manifest()
    site = str(manifest.get("site", ""))
    return BusConfig(
        site=site,
        mode="router",
        connect=tuple(args.connect),
        listen=tuple(args.listen or security.listen_of(manifest)),
        credentials=checked_credentials(store.credentials_file(security.ROUTER_USER)),
        router_auth=store.router_auth(site, security.robot_groups_of(manifest)),
    )


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    shutdown = Shutdown()
    if args.config is not None:
        try:
            conf = zenoh.Config.from_file(str(args.config))
        except zenoh.ZError as exc:
            # one line, without where in Zenoh's sources it was raised
            reason = " ".join(str(exc).split(" at /", 1)[0].replace("|", " ").split())
            raise InvalidInput(
                "--config", f"a readable Zenoh JSON5 configuration ({reason})", str(args.config)
            ) from None
        where = str(args.config)
    else:
        cfg = router_bus(args)
        conf, where = cfg.zenoh_config(), ", ".join(cfg.listen)
    try:
        router = zenoh.open(conf)
    except zenoh.ZError as exc:  # a port another process listens on, an address this host does not have
        reason = "in use by another process" if "in use" in str(exc) else "an address and port this host can listen on"
        flag = "--config" if args.config is not None else "--listen"  # the endpoints are the file's
        raise InvalidInput(flag, f"endpoints free to listen on ({reason})", where) from None
    with router:
        log.info("router up: listening on %s", where)
        shutdown.wait()
    return 0
