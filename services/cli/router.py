"""``prefleet router``: a Zenoh router for a multi-host fleet (or use zenohd with deploy/zenoh-router.json5)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import zenoh

from services.runtime import Shutdown, log, setup_logging


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("router", help=help_text)
    p.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="endpoint to listen on (repeatable; default tcp/0.0.0.0:7447)",
    )
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", help="another router to peer with")
    p.add_argument("--config", type=Path, default=None, help="a Zenoh JSON5 configuration file instead")
    p.add_argument("--log-level", default="INFO")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    shutdown = Shutdown()
    if args.config is not None:
        conf = zenoh.Config.from_file(str(args.config))
    else:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"router"')
        conf.insert_json5("listen/endpoints", json.dumps(args.listen or ["tcp/0.0.0.0:7447"]))
        conf.insert_json5("connect/endpoints", json.dumps(args.connect))
        conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf):
        log.info("router up: listening on %s", ", ".join(args.listen or ["(from config)"]))
        shutdown.wait()
    return 0
