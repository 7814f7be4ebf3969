"""``prefleet robots``: simulated robots that drive the paths they receive and report where they are.

The reference client of the robot contract (README, "The fleet on the bus"):

* it waits for the router if it starts first, and Zenoh reconnects it after a router restart;
* one process per robot: processes started with the same robot id elect the one that drives
  (:mod:`services.robots.election`, also when they start at the same instant); the others wait
  and one takes over when the driver stops. The driver holds ``alive/robots/<robot_id>``;
* it subscribes to each robot's path key, then asks ``learner/robots/current/<robot_id>`` at
  start and whenever the learner's token appears (the learner started or restarted, or this
  process reconnected), so a path sent while it was away is not missed;
* each message replaces the one before; one whose ``seq`` is not above the last one driven is
  stale (a reply that crossed a newer publication) and dropped, and so is a garbled one;
* each robot drives its path in real time (``--time-scale``) from the path's first state and puts
  its status on ``robots/<robot_id>/status`` every ``--status-period`` seconds, at each new path
  and when it arrives (:mod:`services.robots.status`).
"""

from __future__ import annotations

import argparse
import queue
import threading
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import zenoh

from services.bus import acl, security
from services.bus.config import BusConfig
from services.bus.rpc import BusClient
from services.bus.watch import RouterWatch
from services.logs import setup_logging
from services.robots.election import Election
from services.robots.fleet import Robots, close_quietly, open_record
from services.robots.status import STATUS_PERIOD_S, TIME_SCALE, Drives, check_period, check_scale, report
from services.runtime import Shutdown, add_bus_arguments, bus_config, log, open_session
from shared import keys
from shared.contracts.base import encode
from shared.contracts.events import RobotStatus
from shared.errors import InvalidInput

RETRY_CAP_S = 5.0  # the longest wait between two tries to reach the router


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("robots", help=help_text)
    add_bus_arguments(p, metrics=False)
    p.add_argument("--ids", default=None, metavar="ID[,ID...]", help="the robots' ids (instead of --prefix/--count)")
    p.add_argument("--count", type=int, default=3, help="number of robots")
    p.add_argument("--prefix", default="robot", help="robot ids are PREFIX-1 .. PREFIX-N")
    p.add_argument("--record", type=Path, default=None, help="append every received path as a JSON line here")
    p.add_argument(
        "--status-period",
        type=float,
        default=STATUS_PERIOD_S,
        metavar="SECONDS",
        help="put each robot's status (robots/<robot>/status) this often, and at each new path and arrival;"
        " 0: no status reports",
    )
    p.add_argument(
        "--time-scale",
        type=float,
        default=TIME_SCALE,
        metavar="FACTOR",
        help="simulated seconds per second of driving (1: real time)",
    )
    p.set_defaults(run=run)


def robot_ids(args: argparse.Namespace) -> list[str]:
    """``--ids`` or ``PREFIX-1 .. PREFIX-N``; a bad or repeated id is an :class:`InvalidInput`."""
    if args.ids is not None:
        ids = [keys.check_id("--ids", r.strip()) for r in str(args.ids).split(",") if r.strip()]
        if not ids or len(set(ids)) != len(ids):
            raise InvalidInput("--ids", "one or more distinct robot ids separated by commas", args.ids)
        return ids
    if args.count < 1:
        raise InvalidInput("--count", "at least 1", args.count)
    return [keys.check_id("robot", f"{args.prefix}-{k}") for k in range(1, args.count + 1)]


def check_groups(credentials: Path | None, user: str, robots: list[str], flag: str) -> None:
    """Refuse robots the bus user may not receive, when the credentials' folder has the fleet's
    ``bus.json`` (its robot groups are the router's access rules): the router would drop their
    paths and their tokens without a word, and they would listen for nothing.

    Nothing is checked without ``bus.json`` beside the credentials, or for a service user.

    Raises
    ------
    InvalidInput
        Naming ``flag``, the robots without a group of ``user`` and the command that adds them.
    """
    if credentials is None or user in acl.SERVICE_USERS or not (credentials.parent / "bus.json").is_file():
        return
    folder = credentials.parent
    manifest = security.Secrets(folder).manifest()
    groups = security.robot_groups_of(manifest)
    mine = groups.get(user, [])
    missing = [r for r in robots if r not in mine]
    if not missing:
        return
    wanted = {**groups, user: [*mine, *missing]}
    hosts = manifest.get("router_hosts")
    command = " ".join(
        [
            f"prefleet secrets init --dir {folder} --site {manifest.get('site', 'default')}",
            *(f"--router-host {h}" for h in (hosts if isinstance(hosts, list) else ["HOST"])),
            *(f"--robots {g}={','.join(ids)}" for g, ids in wanted.items()),
        ]
    )
    has = f"robots {', '.join(mine)}" if mine else "no robot group"
    raise InvalidInput(
        flag,
        f"robots bus user {user} may receive ({folder / 'bus.json'} gives it {has}); the router would drop the paths"
        f" of {', '.join(missing)}: add them with `{command}` and restart the router (a `prefleet up` fleet:"
        " restart it with --robots N)",
        missing,
    )


def connect(cfg: BusConfig, stop: threading.Event) -> zenoh.Session | None:
    """The session, once the router accepts it: a robot may start before its router (None: stopped)."""
    delay = 0.5
    while True:
        try:
            return open_session(cfg)
        except InvalidInput as exc:
            log.warning("%s; trying again in %.1f s", exc.message, delay)
        if stop.wait(delay):
            return None
        delay = min(RETRY_CAP_S, delay * 2)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    robots = robot_ids(args)  # a bad id: one line naming the flag, exit status 2
    period, scale = check_period(args.status_period), check_scale(args.time_scale)
    cfg = bus_config(args)
    check_groups(args.credentials, cfg.user, robots, "--ids" if args.ids is not None else "--count")
    shutdown = Shutdown()
    record = open_record(args.record) if args.record is not None else None
    session = connect(cfg, shutdown.event)
    if session is None:
        return 0
    with session, ExitStack() as stack:
        if record is not None:
            stack.callback(close_quietly, record)
        stack.callback(RouterWatch(session, cfg.connect).close)  # its router's loss and return are logged
        election = Election(session, cfg.site, robots, str(session.info.zid()))
        stack.callback(election.close)
        if not election.run(shutdown.event):
            return 0
        drives = Drives(robots, scale)
        call = BusClient(session, cfg.site, min(cfg.timeout_s, 5.0), user=cfg.user)
        fleet = Robots(robots, call, record, cfg.user, drives)
        for r in robots:
            sub = session.declare_subscriber(keys.robot_path(cfg.site, r), fleet.receiver(r))
            stack.callback(sub.undeclare)
        for r in robots:
            stack.callback(session.liveliness().declare_token(keys.alive(cfg.site, "robots", r)).undeclare)

        def ask(why: str) -> None:
            log.info("asking the learner for the current paths (%s)", why)
            threading.Thread(
                target=fleet.ask_current, args=(shutdown.event,), name="current-paths", daemon=True
            ).start()

        def on_learner(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                ask("the learner is up")

        watch = session.liveliness().declare_subscriber(keys.alive_all(cfg.site, "learner"), on_learner, history=True)
        stack.callback(watch.undeclare)
        ask("start")
        if period > 0:

            def put(robot: str, status: RobotStatus) -> None:
                session.put(keys.robot_status(cfg.site, robot), encode(status))

            reporter = threading.Thread(
                target=report, args=(put, drives, period, shutdown.event), name="status", daemon=True
            )
            reporter.start()
            stack.callback(reporter.join, 5.0)
            stack.callback(drives.changed.set)  # wakes it to see the shutdown
        log.info("robots %s listening on site %s", ", ".join(robots), cfg.site)
        while not shutdown.event.is_set():
            try:
                robot, payload = fleet.inbox.get(timeout=0.5)
            except queue.Empty:
                continue
            fleet.handle(robot, payload)
    return 0
