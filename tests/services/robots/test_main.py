"""``prefleet robots``: which robots one process drives (``--ids`` or ``--prefix``/``--count``); a record
file it cannot write is one line at start, and a write that fails later (a full disk) is one line in
the log while the robots drive on."""

from __future__ import annotations

import argparse
import contextlib
import logging
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from services.robots.main import add_parser, open_record, robot_ids, write_record
from shared.errors import InvalidInput


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers(), "robots")
    return parser.parse_args(["robots", *argv])


def test_ids_name_one_robot_or_several_and_count_names_a_numbered_fleet() -> None:
    assert robot_ids(parse("--ids", "robot-7")) == ["robot-7"]
    assert robot_ids(parse("--ids", "agv-1, agv-2")) == ["agv-1", "agv-2"]
    assert robot_ids(parse("--count", "2", "--prefix", "dock")) == ["dock-1", "dock-2"]


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (("--ids", ","), "--ids"),
        (("--ids", "a,a"), "--ids"),
        (("--ids", "bad/id"), "--ids"),
        (("--count", "0"), "--count"),
    ],
)
def test_bad_robot_ids_are_refused_naming_the_flag(argv: tuple[str, ...], field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        robot_ids(parse(*argv))
    assert err.value.field == field


def test_a_record_file_it_cannot_write_is_refused_at_start_naming_record(tmp_path: Path) -> None:
    """It listened, then died with a traceback at the first path (under up, restarted until the
    crash loop stopped the fleet); now it never gets as far as the bus."""
    (tmp_path / "a-file").write_text("")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        closed = s.getsockname()[1]
    argv = [sys.executable, "-m", "services.cli", "robots", "--record", str(tmp_path / "a-file" / "paths.jsonl")]
    done = subprocess.run(  # it waited for its router then: the timeout ends that
        [*argv, "--connect", f"tcp/127.0.0.1:{closed}"], check=False, capture_output=True, text=True, timeout=30
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert len(done.stderr.splitlines()) == 1, done.stderr
    assert done.stderr.startswith("prefleet: error: --record: expected a file this process can append to")


def test_a_path_that_cannot_be_recorded_is_one_line_and_not_fatal(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.ERROR, logger="prefleet")
    full = open_record(Path("/dev/full"))  # every write: no space left on the device
    write_record(full, {"robot_id": "robot-1", "states": 3})
    write_record(full, {"robot_id": "robot-2", "states": 4})
    with contextlib.suppress(OSError):  # what is still buffered cannot be written either
        full.close()
    assert [r.getMessage() for r in caplog.records] == [
        "robot-1: could not record its path in /dev/full: No space left on device",
        "robot-2: could not record its path in /dev/full: No space left on device",
    ]
