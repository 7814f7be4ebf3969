"""Learner benchmark: time from an answer to the next query (thesis Table 4.3: 22-54 s per new weight).

Two sessions with the deterministic strategy (pi_minSearch, subset L' of 5 tasks) and a
deterministic simulated operator:

* thesis scale: the warehouse as a 4-connected roadmap at 0.5 m (about 3.9k vertices, 14k
  edges, like the thesis' 3,646 / 12,456) with 20 constraints, planned in-process;
* lattice: the >= 100k-state warehouse lattice, planned through the bus by 2 worker processes.

Each step measured is what the learner does between receiving an answer and showing the next
query: apply the answer, then the policy's LPs and shortest paths. Prints median and p95 per
graph; the last line is the ratio of the thesis' 22 s to our thesis-scale median.
Run: ``./dev bench learner``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from services.planner.dispatcher import WorkerPool
from shared.experiments.deterministic import simulate_session
from shared.lattice import RoadmapConfig, build_lattice, build_roadmap
from shared.planning import InProcessPlanner
from shared.planning.protocol import Planner
from shared.rules.constraints import constraints_of
from shared.rules.features import FeatureMatrix, feature_matrix
from shared.rules.model import Spec
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

sys.path.insert(0, str(Path(__file__).parent))
from local_fleet import SITE, local_fleet

THESIS_SECONDS = 22.0


def twenty_constraints(spec: Spec) -> Spec:
    """The first rules of the sample spec whose constraints add up to 20."""
    rules = []
    for r in spec.rules:
        if len(constraints_of(Spec((*rules, r)))) <= 20:
            rules.append(r)
    return Spec(tuple(rules), name="twenty")


def session_latencies(planner: Planner, features: FeatureMatrix, tasks: list, answers: int, seed: int) -> list[float]:  # type: ignore[type-arg]
    rng = np.random.default_rng(seed)
    w_user = np.where(
        features.signs > 0, rng.uniform(0, 20, features.dim), rng.uniform(0.3, 1.0, features.dim) * features.lower
    )
    return simulate_session(planner, features, tasks, w_user, budget=answers, seed=seed, subset=5, eps=1e-3).latencies


def describe(name: str, times: list[float]) -> float:
    med, p95 = float(np.median(times)), float(np.percentile(times, 95))
    print(f"{name}: {len(times)} answers, answer -> next query median {med * 1000:.1f} ms, p95 {p95 * 1000:.1f} ms")
    return med


def main() -> None:
    argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args()  # --help; no options
    site = generate_warehouse(WarehouseConfig(seed=7, n_tasks=10))
    tasks = list(site.tasks)
    spec20 = twenty_constraints(site.spec)
    roadmap = build_roadmap(site.grid, RoadmapConfig(step_m=0.5, speeds_mps=(1.0,), connectivity=4))
    f_small = feature_matrix(roadmap, spec20, mode="count")  # as the thesis counted (4.2.1)
    small = InProcessPlanner(roadmap, f_small)
    print(f"thesis-scale graph: {roadmap.n_states:,} vertices, {roadmap.n_edges:,} edges, {f_small.dim} constraints")
    t_small = [t for seed in range(3) for t in session_latencies(small, f_small, tasks, 15, seed)]
    med_small = describe("thesis scale (in-process)", t_small)

    lattice = build_lattice(site.grid)
    f_big = feature_matrix(lattice, site.spec)
    with local_fleet(site) as fleet, WorkerPool(fleet.session, SITE, timeout_s=120) as pool:
        fleet.add_worker("w1")
        fleet.add_worker("w2")
        pool.wait_for_workers(2)
        planner = pool.planner("wh", 1)
        planner.plan_batch(tasks[:2], f_big.initial_weights()[None, :].repeat(2, axis=0))  # warm caches
        print(f"lattice: {lattice.n_states:,} states, {lattice.n_edges:,} edges, {f_big.dim} constraints, 2 workers")
        t_big = [t for seed in range(2) for t in session_latencies(planner, f_big, tasks, 10, seed)]
    med_big = describe("lattice (2 workers over the bus)", t_big)
    p95_small, p95_big = float(np.percentile(t_small, 95)), float(np.percentile(t_big, 95))
    print(
        f"targets: thesis scale <= 100 ms {'met' if max(med_small, p95_small) <= 0.1 else 'NOT MET'} "
        f"(median and p95), lattice <= 1 s {'met' if max(med_big, p95_big) <= 1.0 else 'NOT MET'}"
    )
    print(f"ratio thesis 22 s / ours (thesis scale, median): {THESIS_SECONDS / med_small:.0f}x")


if __name__ == "__main__":
    main()
