"""``prefleet robots --count N``: N simulated robots that log and record the paths they receive."""

from __future__ import annotations

import argparse
import json
import queue
import time
from pathlib import Path
from typing import Any

import zenoh

from services.runtime import Shutdown, add_bus_arguments, alive, bus_config, log, service_session, setup_logging
from shared import keys
from shared.contracts.base import decode
from shared.contracts.events import RobotPathMsg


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
