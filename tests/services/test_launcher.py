"""Supervision: a child that dies is restarted after a growing delay; a crash loop stops the fleet."""

from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import Any, cast

import pytest

from services.launcher import CrashLoop, Proc, StartFailed, Supervisor, restart_delay, wait_alive


class FakePopen:
    """A process that runs until ``die()``."""

    def __init__(self) -> None:
        self.returncode: int | None = None

    def poll(self) -> int | None:
        return self.returncode

    def die(self, code: int = -9) -> None:
        self.returncode = code


class Harness:
    def __init__(self, **kw: Any) -> None:
        self.now = 0.0
        self.started: list[str] = []
        self.sup = Supervisor(log_dir=None, spawn_fn=self.spawn, clock=lambda: self.now, **kw)

    def spawn(self, name: str, argv: list[str], *, log_dir: Path | None = None) -> Proc:
        self.started.append(name)
        return Proc(name, cast(Any, FakePopen()))

    def kill(self, k: int = 0) -> None:
        cast(FakePopen, self.sup.children[k].proc.popen).die()


def test_restart_delays_double_up_to_the_cap() -> None:
    assert [restart_delay(n) for n in range(1, 8)] == [0.5, 1.0, 2.0, 4.0, 8.0, 10.0, 10.0]


def test_a_dead_child_is_restarted_after_the_backoff_and_the_others_keep_running() -> None:
    h = Harness()
    h.sup.start("planner-1", ["planner"])
    h.sup.start("planner-2", ["planner"])
    assert h.sup.poll() is None
    h.kill(0)
    assert h.sup.poll() == 0.5 and h.started == ["planner-1", "planner-2"]
    h.now = 0.4
    assert h.sup.poll() == pytest.approx(0.1) and h.started == ["planner-1", "planner-2"]
    h.now = 0.5
    assert h.sup.poll() is None and h.started == ["planner-1", "planner-2", "planner-1"]
    assert h.sup.children[0].proc.popen.poll() is None and h.sup.children[1].failures == 0
    h.now = 1.0
    h.kill(0)  # dies again soon after: twice the delay
    assert h.sup.poll() == 1.0


def test_a_child_that_ran_for_the_whole_window_starts_over_at_the_shortest_delay() -> None:
    h = Harness(window_s=60.0)
    h.sup.start("learner", ["learner"])
    for t in (0.0, 0.5, 1.5):
        h.now = t
        h.kill()
        h.sup.poll()
        h.now += restart_delay(h.sup.children[0].failures)
        h.sup.poll()
    h.now += 61.0
    h.kill()
    assert h.sup.poll() == 0.5


def test_more_restarts_than_the_limit_within_the_window_is_a_crash_loop() -> None:
    h = Harness(limit=5, window_s=60.0)
    h.sup.start("spec_store", ["spec-store"])
    for _ in range(5):
        h.kill()
        due = h.sup.poll()
        assert due is not None
        h.now += due
        assert h.sup.poll() is None
    h.kill()
    with pytest.raises(CrashLoop, match="spec_store exited with -9 after 5 restarts within 60 s"):
        h.sup.poll()


def test_the_restart_line_and_the_crash_loop_say_why_the_child_exited(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """They said only the exit status; the reason (the child's one-line error) was in its log."""
    log_path = tmp_path / "gateway.log"
    log_path.write_text("INFO: started\nprefleet: error: tokens.json:tokens.token: expected at least 24 characters\n")
    h = Harness(limit=1, window_s=60.0)
    h.sup._spawn = lambda name, argv, *, log_dir=None: Proc(name, cast(Any, FakePopen()), log_path)
    h.sup.start("gateway", ["gateway"])
    cast(FakePopen, h.sup.children[0].proc.popen).die(2)
    caplog.set_level(logging.ERROR, logger="services.launcher")
    assert h.sup.poll() == 0.5
    reason = "(prefleet: error: tokens.json:tokens.token: expected at least 24 characters)"
    assert [r.getMessage() for r in caplog.records] == [
        f"gateway exited with 2 {reason}; restarting it in 0.5 s (see {log_path})"
    ]
    h.now = 0.5
    h.sup.poll()
    cast(FakePopen, h.sup.children[0].proc.popen).die(2)
    with pytest.raises(CrashLoop, match=re.escape(f"gateway exited with 2 {reason} after 1 restarts")):
        h.sup.poll()
    h.sup.start("planner-1", ["planner"])  # killed by a signal: its log's last line is not why
    h.kill(1)
    caplog.clear()
    h.sup.children.pop(0)
    h.sup.poll()
    assert caplog.records[0].getMessage().startswith("planner-1 exited with -9; restarting")


def test_a_child_that_exits_before_it_is_ready_is_one_line_with_its_error(tmp_path: Path) -> None:
    """It was "spec_store/main (exited with 2): " and the last 2,000 characters of the log, earlier
    runs' lines included, then "is unavailable; retry in 1 s"."""
    log_path = tmp_path / "spec_store.log"
    earlier = "2026-01-01 prefleet INFO spec_store ready\n2026-01-01 prefleet INFO signal 15: shutting down\n"
    log_path.write_text(earlier + "prefleet: error: --data-dir: expected a database of schema version 5 or lower\n")
    popen = FakePopen()
    popen.die(2)
    proc = Proc("spec_store", cast(Any, popen), log_path)
    with pytest.raises(StartFailed) as err:
        wait_alive(cast(Any, None), "site", "spec_store", "main", timeout=5, proc=proc)
    assert err.value.message == (
        "spec_store/main exited with 2 before it was ready (--data-dir: expected a database of schema version"
        f" 5 or lower) (see {log_path})"
    )
    popen.returncode = -9  # ended by a signal: the log's last line is not why
    with pytest.raises(StartFailed) as err:
        wait_alive(cast(Any, None), "site", "spec_store", "main", timeout=5, proc=proc)
    assert err.value.message == f"spec_store/main exited with -9 before it was ready (see {log_path})"
