"""``prefleet secrets init|rotate``: the bus' CA, certificates, passwords and router configuration.

``init`` makes a secrets folder for a multi-host fleet (``prefleet up`` makes its own in its
data folder): one user per service role and per group of robots, the router's certificate
for the names the services connect to, ``bus.json`` (site, robot groups) and ``router.json5``
(a complete router configuration for ``prefleet router --config`` or zenohd). ``rotate``
replaces passwords, certificates or the CA; routers and services then restart with the new
files (Zenoh reads logins and access rules at start only).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from services.bus import acl, security
from services.bus.config import BusConfig
from shared.errors import InvalidInput
from shared.keys import check_id


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("secrets", help=help_text)
    sp = p.add_subparsers(dest="action", required=True)
    init = sp.add_parser("init", help="create a secrets folder for a multi-host fleet")
    init.add_argument("--dir", type=Path, required=True, help="the secrets folder (created 0700)")
    init.add_argument("--site", default="default")
    init.add_argument(
        "--router-host",
        action="append",
        required=True,
        metavar="HOST",
        help="a DNS name or IP address services use to reach the router (repeatable)",
    )
    init.add_argument(
        "--robots",
        action="append",
        default=None,
        metavar="USER=ID,ID",
        help="a bus user receiving these robots' paths only (repeatable; default: the groups of the folder's"
        " bus.json, else robots=robot-1,robot-2,robot-3)",
    )
    init.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="where the router listens (router.json5, prefleet router; default: where the folder's bus.json says,"
        " else tls/0.0.0.0:7447)",
    )
    rot = sp.add_parser("rotate", help="replace passwords, certificates or the CA of a secrets folder")
    rot.add_argument("--dir", type=Path, required=True)
    rot.add_argument("--passwords", action="store_true", help="new password for every user")
    rot.add_argument("--certificates", action="store_true", help="re-issue every certificate")
    rot.add_argument("--ca", action="store_true", help="a new CA (re-issues every certificate)")
    rot.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="where the router listens (default: where init said)",
    )
    p.set_defaults(run=run)


def parse_groups(items: list[str] | None) -> dict[str, list[str]]:
    """``["robots=robot-1,robot-2"]`` -> ``{"robots": ["robot-1", "robot-2"]}``."""
    if not items:
        return {"robots": ["robot-1", "robot-2", "robot-3"]}
    groups: dict[str, list[str]] = {}
    for item in items:
        user, sep, ids = item.partition("=")
        robots = [check_id("robot_id", r.strip()) for r in ids.split(",") if r.strip()]
        if not sep or not robots:
            raise InvalidInput("--robots", "USER=ROBOT_ID[,ROBOT_ID...]", item)
        groups[check_id("--robots user", user)] = robots
    return groups


def write_router_json5(store: security.Secrets, listen: list[str]) -> Path:
    """A complete router configuration (absolute paths into the folder) for zenohd or --config."""
    manifest = store.manifest()
    site = str(manifest["site"])
    cfg = BusConfig(
        site=site,
        mode="router",
        connect=(),
        listen=tuple(listen),
        credentials=store.credentials(security.ROUTER_USER),
        router_auth=store.router_auth(site, security.robot_groups_of(manifest)),
    )
    doc: dict[str, Any] = {
        "mode": "router",
        "listen": {"endpoints": list(cfg.listen)},
        "connect": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}},
    }
    for path, value in cfg.security_json().items():
        node = doc
        *parents, leaf = path.split("/")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    header = "// prefleet bus router; made by `prefleet secrets`. It holds the router's password: keep it 0600.\n"
    out = store.directory / "router.json5"
    security.write_private(out, (header + json.dumps(doc, indent=2) + "\n").encode())
    return out


def run(args: argparse.Namespace) -> int:
    directory: Path = args.dir.resolve()
    if args.action == "init":
        # init on a folder made before keeps its robot groups and listen endpoints unless told again:
        # run to add a router host, say, it silently put the groups back to robot-1..3
        before = security.Secrets(directory).manifest() if (directory / "bus.json").is_file() else None
        groups = parse_groups(args.robots) if args.robots or before is None else security.robot_groups_of(before)
        acl.access_control(args.site, groups)  # refuses bad names before anything is written
        listen = args.listen or (security.listen_of(before) if before is not None else [security.ROUTER_LISTEN])
        store, written = security.ensure(directory, users=[*acl.SERVICE_USERS, *groups], router_hosts=args.router_host)
        security.write_manifest(store, site=args.site, robot_groups=groups, hosts=args.router_host, listen=listen)
        written.append("bus.json")
    else:
        store = security.Secrets(directory)
        manifest = store.manifest()
        groups = security.robot_groups_of(manifest)
        raw_hosts = manifest.get("router_hosts")
        hosts = [str(h) for h in raw_hosts] if isinstance(raw_hosts, list) else []
        listen = args.listen or security.listen_of(manifest)  # where init said, unless told again
        store, written = security.ensure(
            directory,
            users=[*acl.SERVICE_USERS, *groups],
            router_hosts=hosts,
            new_passwords=args.passwords,
            new_certificates=args.certificates,
            new_ca=args.ca,
        )
        if listen != security.listen_of(manifest):
            site = str(manifest.get("site", ""))
            security.write_manifest(store, site=site, robot_groups=groups, hosts=hosts, listen=listen)
            written.append("bus.json")
    router_file = write_router_json5(store, listen)
    written.append(router_file.name)
    print(f"{directory}: {len(written)} file(s) written" + (f" ({', '.join(written)})" if written else ""))
    print(f"  router host   ca.pem router.pem router.key router.json passwords bus.json ({router_file.name})")
    for user in [u for u in (*acl.SERVICE_USERS, *groups) if u != security.ROUTER_USER]:
        print(f"  {user:<13} ca.pem {user}.pem {user}.key {user}.json")
    print("Keep ca.key where certificates are issued; restart the router, then the services, after a rotation.")
    return 0
