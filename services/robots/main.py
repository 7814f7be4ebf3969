"""``prefleet robots --count N``: N simulated robots that log and record the paths they receive.

On start each robot subscribes to its path key and then asks the learner for the path it
should drive now (``.../learner/robots/current/<robot_id>``), so that a restarted robot drives
on at once instead of waiting for the next change.
"""

from __future__ import annotations

import argparse
import json
import queue
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from services.bus.rpc import BusClient
from services.runtime import Shutdown, add_bus_arguments, alive, bus_config, log, service_session, setup_logging
from shared import keys
from shared.contracts import ops
from shared.contracts.base import decode, encode
from shared.contracts.events import RobotCurrent, RobotPathMsg
from shared.errors import PrefleetError, Unavailable


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("robots", help=help_text)
    add_bus_arguments(p)
    p.add_argument("--count", type=int, default=3, help="number of robots")
    p.add_argument("--prefix", default="robot", help="robot ids are PREFIX-1 .. PREFIX-N")
    p.add_argument("--record", type=Path, default=None, help="append every received path as a JSON line here")
    p.set_defaults(run=run)


def record_line(msg: RobotPathMsg) -> dict[str, Any]:
    return {
        "received_at": time.time(),
        "robot_id": msg.robot_id,
        "spec_id": msg.spec_id,
        "spec_version": msg.spec_version,
        "task_id": msg.task_id,
        "states": int(msg.times.size),
        "duration_s": float(msg.times[-1]) if msg.times.size else 0.0,
        "reason": msg.reason,
        "start": msg.poses[0, :2].tolist() if msg.times.size else None,
        "goal": msg.poses[-1, :2].tolist() if msg.times.size else None,
    }


def ask_current(
    call: BusClient, robots: list[str], inbox: queue.Queue[bytes], stop: threading.Event, attempts: int = 60
) -> None:
    """Ask the learner for each robot's current path until it answers (it may start later)."""
    pending = list(robots)
    for _ in range(attempts):
        left = []
        for robot in pending:
            try:
                reply = call(ops.ROBOT_CURRENT, RobotCurrent(), subject=robot)
            except Unavailable:
                left.append(robot)
                continue
            except PrefleetError as exc:
                log.warning("%s: no current path: %s", robot, exc.message)
                continue
            if reply.path is not None:
                inbox.put(encode(reply.path))
        pending = left
        if not pending or stop.wait(1.0):
            return
    log.warning("the learner did not tell %s their current paths", ", ".join(pending))


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    if args.count < 1:
        log.error("--count must be at least 1")
        return 2
    cfg = bus_config(args)
    shutdown = Shutdown()
    inbox: queue.Queue[bytes] = queue.Queue()
    robots = [keys.check_id("robot", f"{args.prefix}-{k}") for k in range(1, args.count + 1)]
    with service_session(cfg) as session:
        subs: list[zenoh.Subscriber[None]] = [
            session.declare_subscriber(keys.robot_path(cfg.site, r), lambda s: inbox.put(s.payload.to_bytes()))
            for r in robots
        ]
        call = BusClient(session, cfg.site, min(cfg.timeout_s, 5.0), user=cfg.user)
        threading.Thread(
            target=ask_current, args=(call, robots, inbox, shutdown.event), name="current-paths", daemon=True
        ).start()
        try:
            with alive(session, cfg.site, "robots", args.prefix):
                log.info("robots %s listening on site %s", ", ".join(robots), cfg.site)
                while not shutdown.event.is_set():
                    try:
                        payload = inbox.get(timeout=0.5)
                    except queue.Empty:
                        continue
                    try:
                        msg = decode(payload, RobotPathMsg)
                    except Exception as exc:  # a garbled message is logged, never fatal
                        log.warning("ignored a path message: %s", exc)
                        continue
                    line = record_line(msg)
                    log.info(
                        "%s: %s v%d task %s, %d states, %.1f s (%s)",
                        msg.robot_id,
                        msg.spec_id,
                        msg.spec_version,
                        msg.task_id,
                        line["states"],
                        line["duration_s"],
                        msg.reason,
                    )
                    if args.record is not None:
                        args.record.parent.mkdir(parents=True, exist_ok=True)
                        with args.record.open("a", encoding="utf-8") as f:
                            f.write(json.dumps(line) + "\n")
        finally:
            for s in reversed(subs):
                s.undeclare()  # type: ignore[no-untyped-call]
    return 0
