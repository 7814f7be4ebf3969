"""``prefleet up`` supervises its children: a planner killed mid-batch is restarted and the batch
completes; when ``up`` itself is killed with SIGKILL, every child exits and the HTTP port is free."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import zenoh

from services.bus.config import Credentials, client_config
from services.planner.dispatcher import WorkerPool
from shared.lattice import build_lattice
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.sites.warehouse import WarehouseConfig, generate_warehouse
from tests.integration.conftest import free_port
from tests.integration.test_up import wait_for

SITE = "default"


def children(parent: int) -> dict[int, str]:
    """Live child processes of ``parent``: pid -> command line."""
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            args = (entry / "cmdline").read_bytes().decode(errors="replace").replace("\0", " ")
        except OSError:
            continue
        if int(fields[1]) == parent and fields[0] != "Z":
            out[int(entry.name)] = args
    return out


def running(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def port_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def test_a_killed_planner_is_restarted_and_children_die_with_up(tmp_path: Path) -> None:
    data, bus, http = tmp_path / "fleet", free_port(), free_port()
    out = tmp_path / "up.out"
    argv = ["up", "--port", str(bus), "--http-port", str(http), "--data-dir", str(data), "--metrics-base", "0"]
    with out.open("w") as sink:
        up = subprocess.Popen(
            [sys.executable, "-m", "services.cli", *argv, "--robots", "1"],
            stdout=sink,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        wait_for(lambda: "Ctrl-C stops everything" in out.read_text(), 120, "prefleet up")
        admin = client_config(bus, SITE, credentials=Credentials.load(data / "secrets" / "admin.json"))
        wh = generate_warehouse(WarehouseConfig(seed=7, n_tasks=6))
        graph = build_lattice(wh.grid)
        local = InProcessPlanner(graph, feature_matrix(graph, wh.spec))
        f = local.features
        rng = np.random.default_rng(3)
        weights = np.vstack([f.initial_weights(), rng.uniform(f.lower, np.minimum(f.upper, 20), (63, f.dim))])
        procs = children(up.pid)
        victim = next(pid for pid, args in procs.items() if "--id worker-1 " in args)
        with zenoh.open(admin.zenoh_config()) as session, WorkerPool(session, SITE, timeout_s=60) as pool:
            assert pool.wait_for_workers(2) == ["worker-1", "worker-2"]
            planner = pool.planner("warehouse", 1)
            planner.plan_batch(wh.tasks[:1], weights[:2])  # both workers have the graph cached now
            results: list[object] = []
            batch = threading.Thread(target=lambda: results.append(planner.plan_batch(wh.tasks, weights)))
            batch.start()
            assert pool.wait_busy("worker-1", timeout=60)  # the victim has a chunk in flight
            os.kill(victim, signal.SIGKILL)
            batch.join(timeout=180)
            assert not batch.is_alive() and results
            assert pool.resent >= 1  # the victim had chunks in flight: they went to worker-2
            got = np.array([[r.cost for r in row] for row in results[0]])  # type: ignore[attr-defined]
            want = np.array([[r.cost for r in row] for row in local.plan_batch(wh.tasks, weights)])
            np.testing.assert_allclose(got, want, rtol=1e-9)
            # the worker comes back under the same id, as a new process
            wait_for(lambda: pool.workers == ["worker-1", "worker-2"], 120, "worker-1 to rejoin")
        restarted = [pid for pid, args in children(up.pid).items() if "--id worker-1 " in args]
        assert restarted and restarted != [victim]
        assert "planner-1 exited with -9; restarting it in 0.5 s" in out.read_text()
        assert up.poll() is None  # the fleet kept running
        procs = children(up.pid)
        assert len(procs) == 6  # spec_store, 2 planners, learner, robots, gateway
    finally:
        os.kill(up.pid, signal.SIGKILL)
        up.wait(timeout=10)
    try:
        wait_for(lambda: not any(running(pid) for pid in procs), 30, "every child to exit after up was killed")
    except AssertionError as exc:
        left = {pid: args for pid, args in procs.items() if running(pid)}
        for pid in left:  # no orphan outlives the test
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        logs = {p.name: p.read_text(errors="replace")[-1500:] for p in sorted((data / "logs").glob("*.log"))}
        raise AssertionError(f"{exc}; still running: {left}; logs: {logs}") from None
    wait_for(lambda: port_free(http), 30, "the gateway's port to be free")
