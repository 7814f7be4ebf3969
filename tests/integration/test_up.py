"""``prefleet up`` end to end: the whole fleet from one command, robots, revision, clean shutdown."""

from __future__ import annotations

import json
import os
import signal
import socket
import sqlite3
import stat
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
from shapely.geometry import Point, mapping

from services.cli.up import check_free, metrics_ports
from services.gateway.config import DEVELOPMENT_TOKENS
from shared.errors import InvalidInput
from tests.integration.conftest import free_port, wait_for
from tests.integration.metrics_support import Samples, missing, scrape, totals

MANAGER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['fleet-manager']}"}
OPERATOR = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['operator']}"}
SESSION = {"strategy": "deterministic", "tasks": [{"from": "dock-1", "to": "station-2"}], "budget": 5}


def refused_up(*args: str, timeout: float = 30) -> tuple[int, str, str]:
    """``prefleet up *args`` run to its end (a refusal); its exit code, stdout and stderr."""
    argv = [sys.executable, "-m", "services.cli", "up", *args]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, check=False)
    return done.returncode, done.stdout, done.stderr


def records(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def moved(endpoints: list[str], before: Samples) -> dict[str, float] | None:
    """The totals once the answer's count reached the learner's metrics (just after its reply)."""
    now = totals(scrape(*endpoints))
    return now if now["prefleet_learner_answers_total"] > totals(before)["prefleet_learner_answers_total"] else None


def children_of(data_dir: Path) -> list[str]:
    out = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True, check=True).stdout
    return [line for line in out.splitlines() if str(data_dir) in line and "services.cli" in line]


def free_run(count: int) -> int:
    """A port ``p`` with ``p + 1 .. p + count`` free (``--metrics-base``)."""
    for _ in range(50):
        base = free_port()
        try:
            check_free({"--metrics-base": [base + k for k in range(1, count + 1)]})
        except InvalidInput:
            continue
        return base
    raise AssertionError(f"no {count} free ports in a row")


def test_one_command_brings_up_the_fleet_and_stops_it_cleanly(tmp_path: Path) -> None:
    data = tmp_path / "fleet"
    http = free_port()
    base = free_run(4)
    ports = metrics_ports(base, 2)
    up = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "services.cli",
            "up",
            "--port",
            str(free_port()),
            "--http-port",
            str(http),
            "--data-dir",
            str(data),
            "--metrics-base",
            str(base),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    endpoints = [f"http://127.0.0.1:{p}/metrics" for p in ports.values()]
    try:
        url = f"http://127.0.0.1:{http}"
        endpoints.append(f"{url}/metrics")
        c = httpx.Client(base_url=url, timeout=120)

        def ready() -> bool:
            try:
                return c.get("/ready").status_code == 200
            except httpx.TransportError:
                return False

        wait_for(ready, 90, "the gateway to be ready")
        # every metric and label the Grafana dashboard queries is served by the fleet, each
        # metrics port by the child `up` names for it
        before = scrape(*endpoints)
        assert missing(before) == []
        for child, port in ports.items():
            served = {s["service"] for s, _ in scrape(f"http://127.0.0.1:{port}/metrics")["prefleet_queue_depth"]}
            assert served == {child.split("-")[0]}, (child, port, served)
        # a second fleet, or a second spec_store, on this data folder is refused (it answered for
        # the first one's sessions from the same SQLite file, as not found or as a conflict)
        other = ["--port", str(free_port()), "--http-port", str(free_port()), "--metrics-base", "0"]
        for argv, holder in ((["up", *other], "up"), (["spec-store", "--connect", "tcp/127.0.0.1:1"], "spec_store")):
            second = subprocess.run(
                [sys.executable, "-m", "services.cli", *argv, "--data-dir", str(data)],
                check=False,
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert second.returncode == 2, second
            assert second.stderr.startswith(f"prefleet: error: --data-dir: expected a folder no other {holder} uses")
            assert len(second.stderr.splitlines()) == 1 and "prefleet is up" not in second.stdout, second
        paths = data / "robot-paths.jsonl"
        first = wait_for(
            lambda: {r["robot_id"]: r for r in records(paths)} if len(records(paths)) >= 3 else None,
            60,
            "three robots' first paths",
        )
        assert set(first) == {"robot-1", "robot-2", "robot-3"}
        assert all(r["spec_version"] == 1 and r["duration_s"] > 0 for r in first.values())
        spec = c.get("/specs/warehouse", headers=MANAGER).json()
        assert spec["version"] == 1 and spec["author"] == "prefleet up via admin"
        # Close an area on robot-1's route: the robot must receive a new path for version 2.
        start, goal = first["robot-1"]["start"], first["robot-1"]["goal"]
        plan = c.post(
            "/plan",
            json={
                "spec_id": "warehouse",
                "tasks": [{"start": {"x": start[0], "y": start[1]}, "goal": {"x": goal[0], "y": goal[1]}}],
            },
            headers=MANAGER,
        ).json()
        poses = plan["paths"][0]["poses"]
        mid = poses[len(poses) // 2]
        zone = {
            "type": "Feature",
            "id": "closed",
            "properties": {"kind": "avoid_zone"},
            "geometry": mapping(Point(mid[0], mid[1]).buffer(0.9, 4)),
        }
        geo = {**spec["geojson"], "features": [*spec["geojson"]["features"], zone]}
        v2 = c.post(
            "/specs/warehouse/versions", json={"base_version": 1, "geojson": geo, "message": "closed"}, headers=MANAGER
        )
        assert v2.status_code == 201, v2.text
        wait_for(
            lambda: [r for r in records(paths) if r["robot_id"] == "robot-1" and r["spec_version"] == 2],
            60,
            "robot-1's path for version 2",
        )
        # a session and an answer: what the dashboard shows moves with the work just done
        session = c.post("/sessions", json={**SESSION, "spec_id": "warehouse"}, headers=OPERATOR)
        assert session.status_code == 201, session.text
        sid = session.json()["session_id"]
        answered = c.post(f"/sessions/{sid}/answers", json={"iteration": 1, "choice": "b"}, headers=OPERATOR)
        assert answered.status_code == 200, answered.text
        was, now = totals(before), wait_for(lambda: moved(endpoints, before), 30, "the metrics to move")
        assert now["prefleet_planner_workers_live"] == 2 and now["prefleet_learner_sessions_open"] >= 1
        assert now["prefleet_planner_cache_bytes"] > 0 and now["prefleet_pool_resent_total"] == 0  # no worker lost
        assert now["prefleet_learner_replans_waiting"] == 0  # every re-plan went through
        assert now["prefleet_gateway_robot_status_dropped_total"] == 0  # the robots' reports are all read
        unmoved = {k for k in now if now[k] <= was[k]} - {
            "prefleet_planner_workers_live",  # gauges: checked above
            "prefleet_planner_cache_bytes",
            "prefleet_queue_depth",
            "prefleet_pool_resent_total",  # moves when a worker dies mid-batch (test_supervision)
            "prefleet_learner_replans_waiting",  # moves while no planner answers (an alert's metric)
            "prefleet_gateway_robot_status_dropped_total",  # moves on a garbled or forged status report
        }
        assert unmoved == set(), (unmoved, was, now)
    finally:
        started = time.monotonic()
        os.kill(up.pid, signal.SIGTERM)
        code = up.wait(timeout=20)
        took = time.monotonic() - started
        output = up.stdout.read() if up.stdout else ""
    assert code == 0, output
    assert took < 5.0, f"shutdown took {took:.1f} s"
    assert "prefleet is up" in output and f"http://127.0.0.1:{http}" in output
    shown = ", ".join(f"{child} {port}" for child, port in ports.items())
    assert f"metrics     http://127.0.0.1:<port>/metrics: {shown}; gateway /metrics" in output
    wait_for(lambda: not children_of(data), 10, "every child process to exit")
    # the database, logs and robot records are readable by this user only
    assert stat.S_IMODE(data.stat().st_mode) == 0o700 and stat.S_IMODE((data / "logs").stat().st_mode) == 0o700
    written = [p for p in data.rglob("*") if p.is_file() and "secrets" not in p.parts]
    assert data / "prefleet.sqlite3" in written and paths in written
    assert {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in written if p.stat().st_mode & 0o077} == {}


def test_a_port_in_use_is_refused_before_anything_starts(tmp_path: Path) -> None:
    """Another fleet on the bus, HTTP or a metrics port: one line naming the flag, exit 2, no child."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        ports = {"--port": free_port(), "--http-port": free_port(), "--metrics-base": free_port()}
        for flag in ports:
            data = tmp_path / flag.strip("-")
            argv = [
                f"{k}={taken - 1 if k == '--metrics-base' else taken}" if k == flag else f"{k}={v}"
                for k, v in ports.items()
            ]
            code, out, err = refused_up(*argv, "--data-dir", str(data), timeout=60)
            assert code == 2, (flag, out, err)
            assert err.strip().splitlines() == [
                f"prefleet: error: {flag}: expected a free port on 127.0.0.1 (another fleet may be running: "
                f"choose other ports with {flag}), got '{taken} (Address already in use)'"
            ], err
            assert "prefleet is up" not in out and not (data / "logs").exists() and children_of(data) == []


def test_a_token_file_the_gateway_would_refuse_is_refused_before_anything_starts(tmp_path: Path) -> None:
    """It printed "prefleet is up", restarted the gateway five times over 40 s and stopped the
    fleet with exit status 1; the reason was in the gateway's log only."""
    tokens = tmp_path / "tokens.json"
    short = {"name": "ann", "role": "admin", "token": "short"}
    tokens.write_text(json.dumps({"mode": "production", "tokens": [short]}))
    tokens.chmod(0o600)
    data = tmp_path / "fleet"
    argv = ["--port", str(free_port()), "--http-port", str(free_port()), "--metrics-base", "0"]
    code, out, err = refused_up(*argv, "--data-dir", str(data), "--gateway-config", str(tokens))
    assert code == 2, (out, err)
    assert err.strip().splitlines() == [
        f"prefleet: error: {tokens}:tokens.token: expected at least 24 characters for ann"
    ], err
    assert "prefleet is up" not in out and not (data / "logs").exists() and children_of(data) == []


def test_a_data_folder_a_newer_prefleet_wrote_is_refused_before_anything_starts(tmp_path: Path) -> None:
    """spec_store exited, and up said "spec_store/main (exited with 2): " with the tail of its log
    (earlier runs' lines too) and "is unavailable; retry in 1 s", nothing of what to do."""
    data = tmp_path / "fleet"
    data.mkdir()
    db = sqlite3.connect(data / "prefleet.sqlite3")
    db.execute("PRAGMA user_version = 99")
    db.close()
    before = (data / "prefleet.sqlite3").read_bytes()
    argv = ["--port", str(free_port()), "--http-port", str(free_port()), "--metrics-base", "0"]
    code, out, err = refused_up(*argv, "--data-dir", str(data))
    assert code == 2, (out, err)
    [line] = err.strip().splitlines()
    assert line.startswith("prefleet: error: --data-dir: expected a database of schema version ") and line.endswith(
        f"{data / 'prefleet.sqlite3'} has version 99, written by a newer prefleet: run that prefleet on it, "
        "or restore a backup taken before the upgrade (prefleet restore)"
    ), err
    assert "prefleet is up" not in out and not (data / "logs").exists() and children_of(data) == []
    assert (data / "prefleet.sqlite3").read_bytes() == before
