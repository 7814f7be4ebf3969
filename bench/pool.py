"""Planner pool benchmark: throughput of 1 vs 2 workers through the bus, and the bus overhead.

Runs a real router (in this process), spec_store and worker processes on loopback, loads the
bundled warehouse (>= 100k states), and plans the same batch (tasks x weights) in-process,
through one worker and through two. Prints plans/s, the 2-vs-1 speed-up (target >= 1.7x on
2 cores) and the bus overhead per plan against in-process planning; the last line is the ratio.
Run: ``./dev bench pool``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from services.planner.dispatcher import PoolPlanner, WorkerPool
from shared.lattice import build_lattice
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

sys.path.insert(0, str(Path(__file__).parent))
from local_fleet import SITE, local_fleet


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

    with local_fleet(site) as fleet, WorkerPool(fleet.session, SITE, timeout_s=120) as pool:
        pool_planner = pool.planner("wh", 1)
        results = {}
        for k in (1, 2):
            fleet.add_worker(f"w{k}")
            pool.wait_for_workers(k)
            pool_planner.plan_batch(tasks[:1], weights[: 2 * k])  # every worker builds its cache first
            results[k] = timed(pool_planner, tasks, weights, args.repeats)
        single_bus = timed(pool_planner, tasks[:1], weights[:1], 20)
        check = pool_planner.plan_batch(tasks, weights)
        expected = local.plan_batch(tasks, weights)
        assert np.allclose([[r.cost for r in row] for row in check], [[r.cost for r in row] for row in expected])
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
