"""Planner benchmark on the bundled warehouse lattice (>= 100k states, >= 20 rules).

Prints build time and memory, median single-plan latency, batch throughput, and the speed
ratio of the in-process planner to networkx's Dijkstra on the same graph, weights and tasks
(checking both find the same cost). The last line is the ratio. Run: ``./dev bench planner``.
``--large`` first builds a 100 m x 100 m warehouse on a 0.05 m map at 0.5 and 0.25 m lattice steps
and reports states, edges, build time and memory against the same 1.5 GiB budget.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
import tracemalloc

import networkx as nx
import numpy as np

from shared.lattice import LatticeConfig, build_lattice
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.sites.warehouse import WarehouseConfig, generate_warehouse


def networkx_graph(planner: InProcessPlanner, costs: np.ndarray) -> nx.DiGraph:
    g = planner.graph
    ref = nx.DiGraph()
    ref.add_nodes_from(range(g.n_states))
    ref.add_weighted_edges_from(zip(g.edge_src.tolist(), g.edge_dst.tolist(), costs.tolist(), strict=True))
    return ref


BUDGET = 1.5 * 2**30  # bytes: the planner's memory target


def large_sites(seed: int, steps: tuple[float, ...] = (0.5, 0.25)) -> None:
    """A 100 m x 100 m site on a 0.05 m map: can a worker hold its lattice and features?"""
    site = generate_warehouse(WarehouseConfig(width_m=100.0, height_m=100.0, resolution=0.05, seed=seed))
    rows, cols = site.grid.cells.shape
    for step in steps:
        tracemalloc.start()
        t0 = time.perf_counter()
        graph = build_lattice(site.grid, LatticeConfig(step_m=step))
        features = feature_matrix(graph, site.spec)
        build_s = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        held = graph.nbytes + features.phi.data.nbytes + features.phi.indices.nbytes + features.phi.indptr.nbytes
        print(
            f"100 m x 100 m ({cols} x {rows} cells of 0.05 m), {step} m lattice: {graph.n_states:,} states, "
            f"{graph.n_edges:,} edges, built in {build_s:.0f} s; held {held / 2**20:.0f} MiB, peak traced "
            f"{peak / 2**20:.0f} MiB: {'within' if peak < BUDGET else 'OVER'} the 1.5 GiB budget"
        )
        del graph, features


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--tasks", type=int, default=8)
    parser.add_argument("--weights", type=int, default=16, help="weight vectors in the batch")
    parser.add_argument("--nx-plans", type=int, default=4, help="plans timed with networkx")
    parser.add_argument("--large", action="store_true", help="also a 100 m x 100 m site at 0.5 and 0.25 m")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    if args.large:
        large_sites(args.seed)

    site = generate_warehouse(WarehouseConfig(seed=args.seed, n_tasks=args.tasks))
    tracemalloc.start()
    t0 = time.perf_counter()
    graph = build_lattice(site.grid, LatticeConfig())
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    features = feature_matrix(graph, site.spec)
    feat_s = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    planner = InProcessPlanner(graph, features)
    phi_mib = (features.phi.data.nbytes + features.phi.indices.nbytes + features.phi.indptr.nbytes) / 2**20
    print(
        f"lattice: {graph.n_states:,} states, {graph.n_edges:,} edges, {len(site.spec.rules)} rules, "
        f"{features.dim} constraints"
    )
    print(
        f"build: lattice {build_s:.2f} s, features {feat_s:.2f} s; memory: graph {graph.nbytes / 2**20:.1f} MiB, "
        f"Phi {phi_mib:.1f} MiB, peak traced {peak / 2**20:.1f} MiB, process max RSS "
        f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10:.0f} MiB"
    )

    lo, hi = features.lower, np.minimum(features.upper, 60.0)
    weights = np.vstack([features.initial_weights(), rng.uniform(lo, hi, (args.weights - 1, features.dim))])
    t0 = time.perf_counter()
    goals = planner.guide_goals([t.goal for t in site.tasks])  # each goal's backward search, as a worker does on build
    guide_ms = (time.perf_counter() - t0) * 1000 / max(goals, 1)
    singles = []
    for k in range(3 * len(site.tasks)):
        task, w = site.tasks[k % len(site.tasks)], weights[k % len(weights)]
        t0 = time.perf_counter()
        planner.plan(task, w)
        singles.append(time.perf_counter() - t0)
    single_ms = statistics.median(singles) * 1000
    plain, unguided = InProcessPlanner(graph, features, guide=False), []
    for k in range(3 * len(site.tasks)):
        task, w = site.tasks[k % len(site.tasks)], weights[k % len(weights)]
        t0 = time.perf_counter()
        plain.plan(task, w)
        unguided.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    planner.plan_batch(site.tasks, weights)
    batch_s = time.perf_counter() - t0
    n_batch = len(site.tasks) * len(weights)
    print(
        f"single plan: median {single_ms:.1f} ms over {len(singles)} plans (A* guided by the weight bounds, after one "
        f"backward search per goal: {goals} goals, {guide_ms:.1f} ms each); bidirectional Dijkstra alone: median "
        f"{statistics.median(unguided) * 1000:.1f} ms"
    )
    print(
        f"batch: {n_batch} plans ({len(weights)} weights x {len(site.tasks)} tasks) in {batch_s:.2f} s "
        f"= {n_batch / batch_s:.1f} plans/s"
    )

    ours, theirs = [], []
    for k in range(args.nx_plans):
        task, w = site.tasks[k % len(site.tasks)], weights[(k + 1) % len(weights)]
        costs = planner.edge_costs(w)
        ref = networkx_graph(planner, costs)
        for goal_state in planner.resolve_goal(task).tolist():
            ref.add_edge(goal_state, "goal", weight=0.0)
        t0 = time.perf_counter()
        mine = planner.plan(task, w)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref_cost, _ = nx.multi_source_dijkstra(ref, set(planner.resolve_start(task).tolist()), "goal")
        theirs.append(time.perf_counter() - t0)
        if not np.isclose(mine.cost, ref_cost, rtol=1e-9):
            raise SystemExit(f"cost mismatch on {task.task_id}: prefleet {mine.cost} vs networkx {ref_cost}")
    ratio = statistics.median(theirs) / statistics.median(ours)
    print(
        f"networkx Dijkstra: median {statistics.median(theirs) * 1000:.0f} ms per plan, same cost on "
        f"{args.nx_plans} plans"
    )
    checks = {
        "states >= 100k": graph.n_states >= 100_000,
        "rules >= 20": len(site.spec.rules) >= 20,
        "build < 20 s": build_s + feat_s < 20.0,
        "memory < 1.5 GiB": peak < BUDGET,
        "median plan <= 50 ms": single_ms <= 50.0,
        ">= 30x networkx": ratio >= 30.0,
    }
    print("targets: " + ", ".join(f"{name} {'met' if ok else 'NOT MET'}" for name, ok in checks.items()))
    print(f"ratio networkx / prefleet: {ratio:.1f}x")


if __name__ == "__main__":
    main()
