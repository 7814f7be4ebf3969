"""Stopping a service process: SIGTERM starts a bounded stop."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent(
    """
    import os, signal, sys, threading, time
    from services.runtime import Shutdown
    shutdown = Shutdown(grace_s=0.5)
    if sys.argv[1] == "locked":
        with shutdown.event._cond:  # the lock event.wait() and event.set() hold: a signal may come now
            print("ready", flush=True)
            time.sleep(1.0)
    else:
        print("ready", flush=True)
    shutdown.wait()
    if sys.argv[1] == "hang":
        threading.Event().wait()  # a clean-up that never finishes
    if sys.argv[1] == "lock":
        sys.setswitchinterval(1e6)  # a clean-up that keeps the interpreter lock (as a native call may)
        while True:
            pass
    sys.exit(0)
    """
)


def _run(mode: str) -> subprocess.CompletedProcess[str]:
    with subprocess.Popen(
        [sys.executable, "-c", CHILD, mode], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as proc:
        assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
        proc.send_signal(signal.SIGTERM)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()  # a stop that never ends fails the test instead of hanging it
            raise
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize(("mode", "code"), [("clean", 0), ("hang", 70), ("locked", 0)])
def test_a_stop_that_hangs_ends_after_the_grace_period(mode: str, code: int) -> None:
    done = _run(mode)
    assert done.returncode == code
    assert ("still stopping 0.5 s after the signal; exiting now" in done.stderr) == (mode == "hang")


def test_a_stop_that_keeps_the_interpreter_lock_still_ends_and_says_where() -> None:
    done = _run("lock")
    assert done.returncode == 1  # faulthandler's watchdog: the grace timer could not run
    assert "still stopping" not in done.stderr
    assert "most recent call first" in done.stderr and "<string>" in done.stderr  # where it was stuck
