"""``prefleet gateway`` says which mode it runs in, and what that means, before it serves."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

from tests.ports import free_port as _closed_port


def test_a_token_file_without_production_mode_is_said_to_be_unchecked(tmp_path: Path) -> None:
    """The warning said "development tokens are accepted", which they are not with a token file,
    and not that its short tokens and world-readable file went unchecked."""
    tokens = tmp_path / "tokens.json"
    tokens.write_text(json.dumps({"tokens": [{"name": "ann", "role": "admin", "token": "short"}]}))
    tokens.chmod(0o644)
    argv = [sys.executable, "-m", "services.cli", "gateway", "--config", str(tokens), "--port", str(_closed_port())]
    done = subprocess.run(
        [*argv, "--connect", f"tcp/127.0.0.1:{_closed_port()}"], check=False, capture_output=True, text=True
    )
    assert done.returncode == 2, done.stderr  # no router: it never served
    warnings = [line.split(" WARNING ", 1)[1] for line in done.stderr.splitlines() if " WARNING " in line]
    assert warnings == [
        f'gateway in development mode ({tokens} has no "mode": "production"): only its tokens are accepted,'
        " but neither their length nor who may read the file is checked"
    ], done.stderr


def test_a_port_in_use_is_one_line_naming_port_before_the_bus() -> None:
    """Uvicorn said so after the gateway had joined the bus, and the gateway exited with 3."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        argv = [sys.executable, "-m", "services.cli", "gateway", "--port", str(taken)]
        done = subprocess.run(
            [*argv, "--connect", f"tcp/127.0.0.1:{_closed_port()}"], check=False, capture_output=True, text=True
        )
    assert done.returncode == 2, done.stderr
    assert [line for line in done.stderr.splitlines() if "error" in line] == [
        "prefleet: error: --port: expected a free port on 127.0.0.1 (another fleet may be running: choose other"
        f" ports with --port), got '{taken} (Address already in use)'"
    ]
