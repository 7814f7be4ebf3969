"""Planner pool benchmark: throughput of 1 vs 2 workers through the bus, and the bus overhead.

Runs a real router (in this process), spec_store and worker processes on loopback, loads the
bundled warehouse (>= 100k states), and plans the same batch (tasks x weights) in-process,
through one worker and through two. Prints plans/s, the 2-vs-1 speed-up (target >= 1.7x on
2 cores) and the bus overhead per plan against in-process planning; the last line is the ratio.
Run: ``./dev bench pool``.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import zenoh

from services.bus.config import client_config, router_config
from services.bus.rpc import request
from services.launcher import Proc, spawn, stop, wait_alive
from services.planner.dispatcher import PoolPlanner, WorkerPool
from shared import keys
from shared.lattice import build_lattice
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.rules.geojson import spec_to_geojson
from shared.sites.warehouse import WarehouseConfig, generate_warehouse
from shared.wire import grid_to_wire

SITE = "bench"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def timed(planner: InProcessPlanner | PoolPlanner, tasks: list, weights: np.ndarray, repeats: int) -> float:  # type: ignore[type-arg]
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        planner.plan_batch(tasks, weights)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", type=int, default=8)
    parser.add_argument("--weights", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    site = generate_warehouse(WarehouseConfig(seed=7, n_tasks=args.tasks))
    graph = build_lattice(site.grid)
    local = InProcessPlanner(graph, feature_matrix(graph, site.spec))
    f = local.features
    weights = np.random.default_rng(0).uniform(f.lower, np.minimum(f.upper, 60.0), (args.weights, f.dim))
    tasks = list(site.tasks)
    n = len(tasks) * len(weights)
    t_local = timed(local, tasks, weights, args.repeats)
    single_local = timed(local, tasks[:1], weights[:1], 20)

    port = free_port()
    procs: list[Proc] = []
    with (
        tempfile.TemporaryDirectory() as tmp,
        zenoh.open(router_config(port, SITE).zenoh_config()),
        zenoh.open(client_config(port, SITE, timeout_s=60).zenoh_config()) as session,
    ):
        bus = ["--site", SITE, "--connect", f"tcp/127.0.0.1:{port}", "--log-level", "WARNING"]
        try:
            procs.append(spawn("spec_store", ["spec-store", "--data-dir", tmp, *bus], log_dir=Path(tmp)))
            wait_alive(session, SITE, "spec_store", "main", proc=procs[-1])
            h = request(session, keys.store(SITE, "map/put"), {"map": grid_to_wire(site.grid)}, timeout=60)["map_hash"]
            request(
                session,
                keys.store(SITE, "spec/create"),
                {
                    "spec_id": "wh",
                    "map_hash": h,
                    "author": "bench",
                    "message": "bench",
                    "geojson": spec_to_geojson(site.spec),
                },
                timeout=60,
            )
            with WorkerPool(session, SITE, timeout_s=120) as pool:
                pool_planner = pool.planner(map_hash=h, spec_id="wh", spec_version=1, dim=f.dim)
                results = {}
                for k in (1, 2):
                    procs.append(spawn(f"planner-{k}", ["planner", "--id", f"w{k}", *bus], log_dir=Path(tmp)))
                    wait_alive(session, SITE, "planner", f"w{k}", proc=procs[-1])
                    pool.wait_for_workers(k)
                    pool_planner.plan_batch(tasks[:1], weights[: 2 * k])  # every worker builds its cache first
                    results[k] = timed(pool_planner, tasks, weights, args.repeats)
                single_bus = timed(pool_planner, tasks[:1], weights[:1], 20)
                check = pool_planner.plan_batch(tasks, weights)
                expected = local.plan_batch(tasks, weights)
                assert np.allclose(
                    [[r.cost for r in row] for row in check], [[r.cost for r in row] for row in expected]
                )
        finally:
            stop(procs)
    speedup = results[1] / results[2]
    overhead_ms = (results[1] - t_local) / n * 1000
    print(f"workload: {len(tasks)} tasks x {len(weights)} weights = {n} plans on {graph.n_states:,} states")
    print(f"in-process: {n / t_local:.1f} plans/s ({t_local / n * 1000:.2f} ms per plan)")
    print(
        f"1 worker:   {n / results[1]:.1f} plans/s; 2 workers: {n / results[2]:.1f} plans/s (same costs as in-process)"
    )
    print(
        f"bus overhead per plan within a batch: {overhead_ms:.2f} ms ({results[1] / t_local:.2f}x the in-process time)"
    )
    print(
        f"one plan alone: {single_bus * 1000:.1f} ms through the bus vs {single_local * 1000:.1f} ms in-process "
        f"(round-trip overhead {1000 * (single_bus - single_local):.1f} ms)"
    )
    print(f"target 2 workers >= 1.7x one worker: {'met' if speedup >= 1.7 else 'NOT MET'}")
    print(f"ratio 2 workers / 1 worker: {speedup:.2f}x")


if __name__ == "__main__":
    main()
