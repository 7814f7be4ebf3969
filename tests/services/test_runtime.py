"""A service process: SIGTERM starts a bounded stop; a router it cannot reach is one line naming --connect."""

from __future__ import annotations

import argparse
import datetime as dt
import signal
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from services.bus import certs
from services.bus.security import ensure, write_private
from services.cli import build_parser
from services.runtime import CHECKED_BY_SUPERVISOR, checked_credentials
from shared.errors import InvalidInput
from tests.ports import free_port as _closed_port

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


@pytest.mark.parametrize("credentials", [False, True])
def test_a_command_that_finds_no_router_says_so_in_one_line(tmp_path: Path, credentials: bool) -> None:
    depot = Path(__file__).parents[2] / "shared" / "sites" / "data" / "depot" / "depot.yaml"
    argv = [sys.executable, "-m", "services.cli", "import", "map", "--map", str(depot)]
    if credentials:  # a fleet's own bus user: the default endpoint becomes tls/127.0.0.1:7447
        ensure(tmp_path / "secrets", users=["admin"], router_hosts=["127.0.0.1"])
        argv += ["--credentials", str(tmp_path / "secrets" / "admin.json")]
    endpoint = f"{'tls' if credentials else 'tcp'}/127.0.0.1:{_closed_port()}"
    done = subprocess.run([*argv, "--connect", endpoint], check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    error = [line for line in done.stderr.splitlines() if line.startswith("prefleet: error:")]
    assert len(error) == 1 and "--connect" in error[0] and endpoint in error[0]
    assert "--credentials" in error[0]  # the hint for a fleet's TLS router


def test_the_gateway_that_finds_no_router_says_so_before_it_serves() -> None:
    endpoint = f"tcp/127.0.0.1:{_closed_port()}"
    argv = [sys.executable, "-m", "services.cli", "gateway", "--port", str(_closed_port()), "--connect", endpoint]
    done = subprocess.run(argv, check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    error = [line for line in done.stderr.splitlines() if line.startswith("prefleet: error:")]
    assert len(error) == 1 and "--connect" in error[0] and endpoint in error[0]
    assert "Uvicorn running" not in done.stderr  # it never served


def test_a_service_with_an_expired_certificate_says_so_not_that_the_router_is_down(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Zenoh reports an expired certificate as a refused connection, which read as "no router"."""
    store, _ = ensure(tmp_path / "secrets", users=["planner"], router_hosts=["127.0.0.1"])
    ca = (tmp_path / "secrets" / "ca.key").read_bytes(), (tmp_path / "secrets" / "ca.pem").read_bytes()
    monkeypatch.setattr(certs, "_now", lambda: dt.datetime.now(dt.UTC) - dt.timedelta(days=40))
    key, pem = certs.issue(*ca, "planner", days=10)  # ended 30 days ago
    write_private(store.credentials("planner").key, key)
    write_private(store.credentials("planner").cert, pem)
    endpoint = f"tls/127.0.0.1:{_closed_port()}"
    argv = [sys.executable, "-m", "services.cli", "planner", "--connect", endpoint]
    argv += ["--credentials", str(store.credentials_file("planner"))]
    done = subprocess.run(argv, check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    error = [line for line in done.stderr.splitlines() if line.startswith("prefleet: error:")]
    assert len(error) == 1 and error[0].startswith("prefleet: error: credentials.cert: "), error
    assert "expired" in error[0] and "rotate --certificates" in error[0] and "--connect" not in error[0]


def test_the_children_of_up_leave_the_check_to_it_and_load_no_x509_library(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """prefleet up checks its secrets folder once (CHECKED_BY_SUPERVISOR); a child whose credentials
    are in that folder does not load the X.509 library (about 9 MiB in each of six processes), and
    one whose credentials are elsewhere is still checked."""
    store, _ = ensure(tmp_path / "secrets", users=["planner"], router_hosts=["127.0.0.1"])
    path = store.credentials_file("planner")
    store.credentials("planner").key.write_bytes(b"not a key")  # spoiled after up's check
    with pytest.raises(InvalidInput, match="credentials"):
        checked_credentials(path)
    monkeypatch.setenv(CHECKED_BY_SUPERVISOR, str(path.resolve().parent))
    assert checked_credentials(path).user == "planner"
    monkeypatch.setenv(CHECKED_BY_SUPERVISOR, str(tmp_path / "another"))
    with pytest.raises(InvalidInput, match="credentials"):
        checked_credentials(path)
    services = "services.planner.main, services.learner.main, services.gateway.main, services.spec_store.main"
    probe = f"import sys, {services}, services.robots.main; print('cryptography' in sys.modules)"
    loaded = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True, timeout=60)
    assert loaded.stdout.strip() == "False"


@pytest.mark.parametrize("folder", ["a-file", "a-file/below", "db-is-a-folder"])
def test_a_spec_store_that_cannot_write_its_data_folder_says_so_in_one_line(tmp_path: Path, folder: str) -> None:
    """It ended with a traceback (FileExistsError, NotADirectoryError, sqlite3's "unable to open")."""
    (tmp_path / "a-file").write_text("")
    (tmp_path / "db-is-a-folder" / "prefleet.sqlite3").mkdir(parents=True)
    argv = [sys.executable, "-m", "services.cli", "spec-store", "--data-dir", str(tmp_path / folder)]
    done = subprocess.run(
        [*argv, "--connect", f"tcp/127.0.0.1:{_closed_port()}"], check=False, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.startswith("prefleet: error: --data-dir: expected a folder this process can write")
    assert len(done.stderr.splitlines()) == 1, done.stderr


def test_a_metrics_port_in_use_is_one_line_naming_it() -> None:
    """It was a traceback (OSError from the metrics server) on a host where the port was taken."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        argv = [sys.executable, "-m", "services.cli", "planner", "--metrics-port", str(taken)]
        done = subprocess.run(
            [*argv, "--connect", f"tcp/127.0.0.1:{_closed_port()}"], check=False, capture_output=True, text=True
        )
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.splitlines() == [
        f"prefleet: error: --metrics-port: expected a free port on 127.0.0.1 (Address already in use), got {taken}"
    ]


def test_only_the_services_with_a_metrics_port_take_the_metrics_options() -> None:
    """The gateway (metrics on its HTTP port) and the robots took --metrics-port and ignored it."""
    for command, serves in {
        "spec-store": True,
        "planner": True,
        "learner": True,
        "gateway": False,
        "robots": False,
    }.items():
        sub = next(a for a in build_parser(command)._actions if isinstance(a, argparse._SubParsersAction))
        flags = {f for a in sub.choices[command]._actions for f in a.option_strings}
        assert ({"--metrics-port", "--metrics-host"} <= flags) == serves, command
        assert serves or not flags & {"--metrics-port", "--metrics-host"}, command
