"""Starting and stopping service processes (the bring-up and the integration tests)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import zenoh

from shared import keys
from shared.errors import Unavailable

PARENT_ENV = "PREFLEET_PARENT_PID"  # a child whose parent is gone shuts itself down (see runtime.Shutdown)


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


def stop(procs: list[Proc], timeout: float = 4.0) -> None:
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
    """Block until the liveliness token of ``service/instance`` is seen (or the process died)."""
    key = keys.alive(site, service, instance)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.popen.poll() is not None:
            tail = proc.log_path.read_text(errors="replace")[-2000:] if proc.log_path else ""
            raise Unavailable(f"{service}/{instance} (exited with {proc.popen.returncode}): {tail}")
        if any(r.ok is not None for r in session.liveliness().get(key, timeout=0.5)):
            return
        time.sleep(0.1)
    raise Unavailable(f"{service}/{instance} after {timeout:g} s")
