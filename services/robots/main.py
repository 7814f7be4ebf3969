"""``prefleet robots``: simulated robots that log and record the paths they receive.

The reference client of the robot contract (README, "The fleet on the bus"):

* it waits for the router if it starts first, and Zenoh reconnects it after a router restart;
* one process per robot: processes started with the same robot id elect the one that drives
  (:mod:`services.robots.election`, also when they start at the same instant); the others wait
  and one takes over when the driver stops. The driver holds ``alive/robots/<robot_id>``;
* it subscribes to each robot's path key, then asks ``learner/robots/current/<robot_id>`` at
  start and whenever the learner's token appears (the learner started or restarted, or this
  process reconnected), so a path sent while it was away is not missed;
* each message replaces the one before; one whose ``seq`` is not above the last one driven is
  stale (a reply that crossed a newer publication) and dropped, and so is a garbled one.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import queue
import threading
import time
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import IO, Any

import zenoh

from services.bus import acl, security
from services.bus.config import BusConfig
from services.bus.rpc import BusClient
from services.bus.watch import RouterWatch
from services.logs import setup_logging
from services.robots.election import Election
from services.runtime import Shutdown, add_bus_arguments, bus_config, log, open_session
from shared import keys
from shared.contracts import ops
from shared.contracts.base import decode, encode
from shared.contracts.events import RobotCurrent, RobotPathMsg
from shared.errors import InvalidInput, PrefleetError, Unavailable

ASK_ATTEMPTS = 60  # once a second: a learner starting, or a router whose rules let no token be watched
RETRY_CAP_S = 5.0  # the longest wait between two tries to reach the router


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("robots", help=help_text)
    add_bus_arguments(p, metrics=False)
    p.add_argument("--ids", default=None, metavar="ID[,ID...]", help="the robots' ids (instead of --prefix/--count)")
    p.add_argument("--count", type=int, default=3, help="number of robots")
    p.add_argument("--prefix", default="robot", help="robot ids are PREFIX-1 .. PREFIX-N")
    p.add_argument("--record", type=Path, default=None, help="append every received path as a JSON line here")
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


def record_line(msg: RobotPathMsg) -> dict[str, Any]:
    return {
        "received_at": time.time(),
        "robot_id": msg.robot_id,
        "seq": msg.seq,
        "spec_id": msg.spec_id,
        "spec_version": msg.spec_version,
        "task_id": msg.task_id,
        "states": int(msg.times.size),
        "duration_s": float(msg.times[-1]) if msg.times.size else 0.0,
        "reason": msg.reason,
        "start": msg.poses[0, :2].tolist() if msg.times.size else None,
        "goal": msg.poses[-1, :2].tolist() if msg.times.size else None,
    }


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


class Robots:
    """The robots of one process: what they drive, and the messages that reach them."""

    def __init__(self, robots: list[str], call: BusClient, record: IO[str] | None, user: str = "robots") -> None:
        self.robots, self.call, self.record, self.user = robots, call, record, user
        self.inbox: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self.seq = {r: -1 for r in robots}  # the seq each robot drives (-1: none yet)
        self._asking = threading.Lock()

    def receiver(self, robot: str) -> Callable[[zenoh.Sample], None]:
        """The subscriber callback of ``robot``'s path key (it only queues: never blocks Zenoh)."""
        return lambda sample: self.inbox.put((robot, sample.payload.to_bytes()))

    def ask_current(self, stop: threading.Event) -> None:
        """Ask the learner for each robot's current path (it may be starting: a few tries)."""
        with self._asking:
            pending = list(self.robots)
            for _ in range(ASK_ATTEMPTS):
                left = []
                for robot in pending:
                    try:
                        reply = self.call(ops.ROBOT_CURRENT, RobotCurrent(), subject=robot)
                    except Unavailable:
                        left.append(robot)
                        continue
                    except PrefleetError as exc:
                        log.warning("%s: no current path: %s", robot, exc.message)
                        continue
                    if reply.path is not None:
                        self.inbox.put((robot, encode(reply.path)))
                pending = left
                if not pending or stop.wait(1.0):
                    return
            log.warning(
                "no current path for %s after %d tries: the learner is not up, or the router's access rules do not let"
                " bus user %s ask for and receive these robots' paths (its robot groups in bus.json, `prefleet secrets"
                " init --robots`); asked again when the learner's token appears",
                ", ".join(pending),
                ASK_ATTEMPTS,
                self.user,
            )

    def handle(self, robot: str, payload: bytes) -> None:
        """Drive a new message, drop a stale or garbled one."""
        try:
            msg = decode(payload, RobotPathMsg)
        except Exception as exc:  # a garbled message is logged, never fatal
            log.warning("%s: ignored a path message: %s", robot, exc)
            return
        if msg.robot_id != robot:
            log.warning("%s: ignored a path message for %s", robot, msg.robot_id)
            return
        if msg.seq and msg.seq <= self.seq[robot]:  # 0: from a learner before seqs, order unknown
            log.info("%s: ignored seq %d, not newer than the seq %d it drives", robot, msg.seq, self.seq[robot])
            return
        self.seq[robot] = msg.seq
        line = record_line(msg)
        if msg.times.size == 0:
            log.info("%s: stop (seq %d): %s", robot, msg.seq, msg.reason)
        else:
            log.info(
                "%s: %s v%d task %s, %d states, %.1f s (seq %d: %s)",
                robot,
                msg.spec_id,
                msg.spec_version,
                msg.task_id,
                line["states"],
                line["duration_s"],
                msg.seq,
                msg.reason,
            )
        if self.record is not None:
            write_record(self.record, line)


def open_record(path: Path) -> IO[str]:
    """The record file, opened for appending at start: one this process cannot write is refused
    naming ``--record`` before any robot listens."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return path.open("a", encoding="utf-8")
    except OSError as exc:
        raise InvalidInput("--record", f"a file this process can append to ({exc.strerror})", str(path)) from None


def write_record(record: IO[str], line: dict[str, Any]) -> None:
    """Append one path; a write that fails (a full disk) is one line in the log, and the robots
    drive on: the record is their log, not what they drive."""
    try:
        record.write(json.dumps(line) + "\n")
        record.flush()
    except OSError as exc:
        log.error("%s: could not record its path in %s: %s", line["robot_id"], record.name, exc.strerror)


def close_quietly(record: IO[str]) -> None:
    with contextlib.suppress(OSError):  # what could not be written was logged already
        record.close()


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    robots = robot_ids(args)  # a bad id: one line naming the flag, exit status 2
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
        fleet = Robots(robots, BusClient(session, cfg.site, min(cfg.timeout_s, 5.0), user=cfg.user), record, cfg.user)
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
        log.info("robots %s listening on site %s", ", ".join(robots), cfg.site)
        while not shutdown.event.is_set():
            try:
                robot, payload = fleet.inbox.get(timeout=0.5)
            except queue.Empty:
                continue
            fleet.handle(robot, payload)
    return 0
