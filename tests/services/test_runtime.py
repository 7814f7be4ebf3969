"""Stopping a service process: SIGTERM starts a bounded stop."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent(
    """
    import os, signal, sys, threading
    from services.runtime import Shutdown
    shutdown = Shutdown(grace_s=0.5)
    print("ready", flush=True)
    shutdown.wait()
    if sys.argv[1] == "hang":
        threading.Event().wait()  # a clean-up that never finishes
    sys.exit(0)
    """
)


def _run(mode: str) -> subprocess.CompletedProcess[str]:
    with subprocess.Popen(
        [sys.executable, "-c", CHILD, mode], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as proc:
        assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize(("mode", "code"), [("clean", 0), ("hang", 70)])
def test_a_stop_that_hangs_ends_after_the_grace_period(mode: str, code: int) -> None:
    done = _run(mode)
    assert done.returncode == code
    assert ("still stopping 0.5 s after the signal; exiting now" in done.stderr) == (mode == "hang")
