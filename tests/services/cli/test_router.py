"""``prefleet router`` refuses in one line what it cannot do: a port in use, an endpoint off this
machine without the secrets, a configuration file it cannot read."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest

from services.cli import build_parser, main
from services.cli.router import router_bus


def router(*argv: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-m", "services.cli", "router", *argv], check=False, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    return done.stderr.splitlines()


def test_a_port_in_use_is_one_line_naming_listen() -> None:
    """It was a zenoh.ZError traceback."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        endpoint = f"tcp/127.0.0.1:{busy.getsockname()[1]}"
        assert router("--listen", endpoint) == [
            "prefleet: error: --listen: expected endpoints free to listen on (in use by another process),"
            f" got '{endpoint}'"
        ]


def test_an_endpoint_off_this_machine_needs_the_secrets() -> None:
    """It named --credentials, an option the router does not have."""
    assert router("--listen", "tcp/0.0.0.0:7447") == [
        "prefleet: error: --secrets: expected the bus secrets folder to listen off this machine"
        " (without it: a loopback --listen only), got 'tcp/0.0.0.0:7447'"
    ]


@pytest.mark.parametrize("exists", [False, True])
def test_a_configuration_it_cannot_read_is_one_line_naming_config(tmp_path: Path, exists: bool) -> None:
    config = tmp_path / "router.json5"
    if exists:
        config.write_text("{mode: ")  # not JSON5
    (line,) = router("--config", str(config))
    assert line.startswith("prefleet: error: --config: expected a readable Zenoh JSON5 configuration (")
    assert "got '/" in line and "/root/" not in line and ".cargo" not in line


def test_with_secrets_it_listens_where_init_said(tmp_path: Path) -> None:
    """It listened on tls/0.0.0.0:7447 unless told again, whatever `secrets init --listen` had said."""
    folder = tmp_path / "secrets"
    init = ["secrets", "init", "--dir", str(folder), "--router-host", "127.0.0.1", "--listen", "tls/127.0.0.1:7600"]
    assert main(init) == 0
    parsed = build_parser("router").parse_args(["router", "--secrets", str(folder)])
    assert router_bus(parsed).listen == ("tls/127.0.0.1:7600",)
    parsed = build_parser("router").parse_args(["router", "--secrets", str(folder), "--listen", "tls/127.0.0.1:7601"])
    assert router_bus(parsed).listen == ("tls/127.0.0.1:7601",)  # the command line still wins
