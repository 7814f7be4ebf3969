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

from services.bus import acl, security
from services.robots.fleet import open_record, write_record
from services.robots.main import add_parser, check_groups, robot_ids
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


@pytest.fixture(scope="module")
def secrets(tmp_path_factory: pytest.TempPathFactory) -> security.Secrets:
    """A fleet's secrets folder whose robots user may receive robot-1..3, and a robot-9 user of its own."""
    groups = {"robots": ["robot-1", "robot-2", "robot-3"], "robot-9": ["robot-9"]}
    store, _ = security.ensure(
        tmp_path_factory.mktemp("secrets"), users=[*acl.SERVICE_USERS, *groups], router_hosts=("10.0.0.5",)
    )
    security.write_manifest(store, site="depot", robot_groups=groups, hosts=("10.0.0.5",))
    return store


def test_robots_their_bus_user_may_not_receive_are_refused_at_once_naming_them_and_the_fix(
    secrets: security.Secrets,
) -> None:
    """They listened and got nothing: the router drops what its rules do not allow, without a word,
    and the only sign was a warning a minute later blaming the learner."""
    creds = secrets.credentials_file("robots")
    robots = robot_ids(parse("--count", "5"))
    with pytest.raises(InvalidInput) as err:
        check_groups(creds, "robots", robots, "--count")
    e = err.value
    assert e.field == "--count" and e.got == "['robot-4', 'robot-5']"
    assert e.expected is not None and "bus user robots may receive" in e.expected
    assert "gives it robots robot-1, robot-2, robot-3" in e.expected
    command = (
        f"prefleet secrets init --dir {secrets.directory} --site depot --router-host 10.0.0.5"
        " --robots robots=robot-1,robot-2,robot-3,robot-4,robot-5 --robots robot-9=robot-9"
    )  # every group kept: init replaces the groups it is given
    assert f"`{command}` and restart the router" in e.expected
    check_groups(creds, "robots", robots[:3], "--count")  # its own robots pass
    with pytest.raises(InvalidInput, match=r"gives it robots robot-9\); the router would drop the paths of robot-8"):
        check_groups(secrets.credentials_file("robot-9"), "robot-9", ["robot-8"], "--ids")


def test_without_the_fleets_bus_json_or_for_a_service_user_nothing_is_checked(
    secrets: security.Secrets, tmp_path: Path
) -> None:
    alone = tmp_path / "robots.json"
    alone.write_bytes(secrets.credentials_file("robots").read_bytes())  # copied to a robot's host, alone
    check_groups(alone, "robots", ["robot-4"], "--ids")
    check_groups(None, "local", ["robot-4"], "--ids")  # a bus without logins
    check_groups(secrets.credentials_file("admin"), "admin", ["robot-4"], "--ids")


def test_the_robots_command_refuses_them_in_one_line_before_it_waits_for_its_router(
    secrets: security.Secrets,
) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        closed = s.getsockname()[1]
    argv = [sys.executable, "-m", "services.cli", "robots", "--count", "5", "--site", "depot"]
    creds = str(secrets.credentials_file("robots"))
    done = subprocess.run(  # before the fix it waited for the router: the timeout would end that
        [*argv, "--credentials", creds, "--connect", f"tls/127.0.0.1:{closed}"],
        check=False,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
    assert "--count: expected robots bus user robots may receive" in done.stderr
    assert "got ['robot-4', 'robot-5']" in done.stderr
