"""Starting, supervising and stopping service processes (the bring-up and the integration tests).

Every child runs ``python -m services.cli ...`` in its own process group and learns its
parent's pid (``PREFLEET_PARENT_PID``): it gets SIGTERM when the parent dies, even by SIGKILL
(see :func:`services.runtime.follow_parent`). Children must therefore be started from a thread
that lives as long as the parent, here always the main thread.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import zenoh

from services.logs import message_of
from services.runtime import PARENT_ENV
from shared import keys
from shared.errors import PrefleetError, Unavailable

log = logging.getLogger(__name__)


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path | None = None
    log_file: IO[bytes] | None = field(default=None, repr=False)


def spawn(name: str, argv: list[str], *, log_dir: Path | None = None, env: dict[str, str] | None = None) -> Proc:
    """Start ``prefleet <argv>`` in its own process group, logging to ``log_dir/name.log``."""
    out: IO[bytes] | int = subprocess.DEVNULL
    log_file = None
    log_path = None
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
        log_path = log_dir / f"{name}.log"
        log_file = log_path.open("ab")
        out = log_file
    popen = subprocess.Popen(
        [sys.executable, "-m", "services.cli", *argv],
        stdout=out,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env={**os.environ, PARENT_ENV: str(os.getpid()), **(env or {})},
        start_new_session=True,
    )
    return Proc(name, popen, log_path, log_file)


def stop(procs: list[Proc], timeout: float = 3.0) -> None:
    """SIGTERM every process, wait up to ``timeout`` seconds in all, then SIGKILL what is left."""
    for p in reversed(procs):
        if p.popen.poll() is None:
            os.killpg(p.popen.pid, signal.SIGTERM)
    deadline = time.monotonic() + timeout
    for p in reversed(procs):
        try:
            p.popen.wait(timeout=max(0.05, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.popen.pid, signal.SIGKILL)
            p.popen.wait(timeout=5)
        if p.log_file is not None:
            p.log_file.close()


def wait_alive(
    session: zenoh.Session, site: str, service: str, instance: str, *, timeout: float = 30.0, proc: Proc | None = None
) -> None:
    """Block until the liveliness token of ``service/instance`` is seen.

    Raises
    ------
    StartFailed
        The process exited first: its exit status and the last line of its log (its error).
    Unavailable
        No token within ``timeout`` seconds.
    """
    key = keys.alive(site, service, instance)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.popen.poll() is not None:
            code = proc.popen.returncode
            last = last_line(proc.log_path) if code > 0 else None  # a signal says it all
            why = f" ({last.removeprefix('prefleet: error: ')})" if last else ""
            where = f" (see {proc.log_path})" if proc.log_path else ""
            raise StartFailed(f"{service}/{instance} exited with {code} before it was ready{why}{where}")
        if any(r.ok is not None for r in session.liveliness().get(key, timeout=0.5)):
            return
        time.sleep(0.1)
    raise Unavailable(f"{service}/{instance} after {timeout:g} s")


def last_line(path: Path | None, limit: int = 300) -> str | None:
    """The last line a child wrote to its log (its error, when it exited with one; of a JSON line, its message), at most
    ``limit`` characters; None without a log or a line."""
    if path is None:
        return None
    try:
        with path.open("rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - 4096))
            tail = f.read().decode(errors="replace")
    except OSError:
        return None
    lines = [line.strip() for line in tail.splitlines() if line.strip()]
    if not lines:
        return None
    last = message_of(lines[-1])  # a JSON log line's message, not its JSON
    return last if len(last) <= limit else last[: limit - 1] + "…"


def restart_delay(failures: int, *, base_s: float = 0.5, cap_s: float = 10.0) -> float:
    """Seconds before restarting a child that failed ``failures`` times in a row (>= 1).

    Exponential backoff ``min(cap, base * 2**(failures - 1))``: 0.5, 1, 2, 4, 8, 10, 10, ... s.
    """
    return float(min(cap_s, base_s * 2.0 ** max(0, failures - 1)))


class StartFailed(PrefleetError):
    """A child exited before it was ready (its error is the last line of its log)."""

    code = "start_failed"


class CrashLoop(PrefleetError):
    """A child kept dying: more than the allowed restarts within the window."""

    code = "crash_loop"


@dataclass
class Child:
    """One supervised service process and its restart history."""

    name: str
    argv: list[str]
    proc: Proc
    started_at: float
    failures: int = 0  # exits in a row, each after less than the window of running
    restarts: deque[float] = field(default_factory=deque)  # when it was restarted (monotonic s)
    due: float | None = None  # when to start it again, while it is down


class Supervisor:
    """Keeps children running: a child that exits is started again after a backoff.

    A child that ran for at least ``window_s`` before exiting starts over at the shortest
    delay. One restarted more than ``limit`` times within ``window_s`` seconds makes
    :meth:`poll` raise :class:`CrashLoop` (the bring-up then stops everything).
    :meth:`poll` must be called from the thread that started the children.
    """

    def __init__(
        self,
        *,
        log_dir: Path | None,
        limit: int = 5,
        window_s: float = 60.0,
        base_s: float = 0.5,
        cap_s: float = 10.0,
        spawn_fn: Callable[..., Proc] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.children: list[Child] = []
        self._log_dir = log_dir
        self._limit, self._window, self._base, self._cap = limit, window_s, base_s, cap_s
        self._spawn = spawn_fn or spawn
        self._clock = clock

    @property
    def procs(self) -> list[Proc]:
        return [c.proc for c in self.children]

    def start(self, name: str, argv: list[str]) -> Proc:
        proc = self._spawn(name, argv, log_dir=self._log_dir)
        self.children.append(Child(name, argv, proc, self._clock()))
        return proc

    def poll(self) -> float | None:
        """Reap exited children, restart those due; seconds until the next restart is due."""
        now = self._clock()
        for c in self.children:
            if c.due is None and c.proc.popen.poll() is not None:
                self._schedule(c, now)
            if c.due is not None and c.due <= now:
                c.due = None
                c.restarts.append(now)
                if c.proc.log_file is not None:
                    c.proc.log_file.close()
                c.proc = self._spawn(c.name, c.argv, log_dir=self._log_dir)
                c.started_at = now
        pending = [c.due - now for c in self.children if c.due is not None]
        return max(0.0, min(pending)) if pending else None

    def _schedule(self, c: Child, now: float) -> None:
        code = c.proc.popen.returncode
        last = last_line(c.proc.log_path) if code is not None and code > 0 else None  # a signal says it all
        why = f" ({last})" if last else ""
        c.failures = 1 if now - c.started_at >= self._window else c.failures + 1
        while c.restarts and now - c.restarts[0] > self._window:
            c.restarts.popleft()
        if len(c.restarts) >= self._limit:
            raise CrashLoop(
                f"{c.name} exited with {code}{why} after {len(c.restarts)} restarts within {self._window:g} s; "
                f"stopping the fleet (see {c.proc.log_path})"
            )
        delay = restart_delay(c.failures, base_s=self._base, cap_s=self._cap)
        log.error("%s exited with %s%s; restarting it in %.1f s (see %s)", c.name, code, why, delay, c.proc.log_path)
        c.due = now + delay
