"""The robots of one ``prefleet robots`` process: the paths that reach them, which they drive, the record."""

from __future__ import annotations

import contextlib
import json
import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import zenoh

from services.bus.rpc import BusClient
from services.robots.status import Drives
from services.runtime import log
from shared.contracts import ops
from shared.contracts.base import decode, encode
from shared.contracts.events import RobotCurrent, RobotPathMsg
from shared.errors import InvalidInput, PrefleetError, Unavailable

ASK_ATTEMPTS = 60  # once a second: a learner starting, or a router whose rules let no token be watched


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


class Robots:
    """The robots of one process: what they drive, and the messages that reach them."""

    def __init__(
        self,
        robots: list[str],
        call: BusClient,
        record: IO[str] | None,
        user: str = "robots",
        drives: Drives | None = None,
    ) -> None:
        self.robots, self.call, self.record, self.user = robots, call, record, user
        self.drives = drives or Drives(robots)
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
        self.drives.start(msg)  # from its first state (a stop: where it is)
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
