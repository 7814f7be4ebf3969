"""Corrections benchmark: the QP of eqs. 9.11-9.12 after 20 corrections, and the next query.

On the Nav2 depot lattice of the chapter 9 experiment (about 11,000 states, 2,700 cost-map
cells, 12 motion primitives), an optimal simulated corrector answers Algorithm 7 over 10 training
tasks until 20 corrections are in. Then, for each solver (OSQP, pinned, and Clarabel):

* QP: the weight update when the 20th correction arrives, warm-started from the solution with 19
  (the problem already built; median of 10);
* next query: from the operator's answer to the next shown path, i.e. the update plus planning the
  optimal path of all 10 training tasks under the new weights (the thesis planned every task to
  sample one, 11-20 s), median of 10.

The last line is the ratio of the thesis' 9 s per QP to ours. Run: ``./dev bench corrections``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from shared.experiments.corrections import build_setup, hidden_cells, random_tasks
from shared.lattice import LatticeConfig, build_lattice
from shared.learning.corrections.features import correction_features
from shared.learning.corrections.learner import CorrectionsLearner, CorrectionsState
from shared.learning.corrections.users import OptimalCorrector
from shared.sites.depot import depot_site

THESIS_QP_S = 9.0
LATTICE = LatticeConfig(step_m=0.87, speeds_mps=(0.0, 0.5, 1.0), max_turn_speed_mps=1.0)


def main() -> None:
    argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args()  # --help; no options
    site = depot_site(n_tasks=8)
    graph = build_lattice(site.grid, LATTICE)
    features = correction_features(graph, 0.35)
    rng = np.random.default_rng(3)
    setup = build_setup(site.grid, graph, features, rng)
    print(
        f"depot lattice: {graph.n_states:,} states, {graph.n_edges:,} edges; |M| = {features.n_cells:,} cells, "
        f"|B| = {features.n_motions} primitives: {features.dim:,} weights"
    )
    user = OptimalCorrector(hidden_cells(setup, list(rng.choice(len(setup.areas), 25, replace=False))), setup.u_star)
    tasks = random_tasks(setup, 10, rng)
    learner = CorrectionsLearner(features, lam=0.5, eps=user.tol)
    state: CorrectionsState = learner.start(len(tasks))
    while len(state.corrections) < 20:
        if state.done:  # every task was fine: bring them back with fresh tasks so that 20 corrections arrive
            tasks = random_tasks(setup, 10, rng, prefix=f"t{len(state.corrections)}-")
            state = CorrectionsState(state.w, state.u, tuple(range(10)), state.corrections, state.iteration)
        shown = learner.propose(state, setup.planner, tasks, rng)
        assert shown is not None
        q = user.correct(setup.planner, tasks[shown.task_index], shown.path, (state.w, state.u), rng)
        state = learner.update(state, shown, q)
    a, b = learner.rows(state.corrections)
    print(f"{len(state.corrections)} corrections after {state.iteration} iterations; QP rows {a.shape}")
    medians = {}
    for solver in ("OSQP", "CLARABEL"):
        lrn = CorrectionsLearner(features, lam=0.5, eps=user.tol, solver=solver)
        assert lrn.qp is not None
        t0 = time.perf_counter()
        lrn.qp.solve(a, b)
        first = time.perf_counter() - t0
        qp_times, query_times = [], []
        for _ in range(10):
            lrn.qp.solve(a[:-1], b[:-1])  # the state before the 20th correction
            t0 = time.perf_counter()
            lrn.qp.solve(a, b)
            qp_times.append(time.perf_counter() - t0)
            lrn.qp.solve(a[:-1], b[:-1])
            t0 = time.perf_counter()
            w, u, _ = lrn.solve(state.corrections, state)
            setup.planner.plan_batch(tasks, np.concatenate([w, u - 1.0])[None, :])
            query_times.append(time.perf_counter() - t0)
        medians[solver] = float(np.median(qp_times))
        print(
            f"{solver:8s}: first solve (build + factorise) {first:.2f} s; QP median {np.median(qp_times):.3f} s, "
            f"p95 {np.percentile(qp_times, 95):.3f} s; answer -> next query (QP + 10 plans) median "
            f"{np.median(query_times):.3f} s (targets: QP <= 1 s, next query <= 1 s)"
        )
    print(f"ratio thesis 9 s / ours (OSQP QP median): {THESIS_QP_S / medians['OSQP']:.0f}x")


if __name__ == "__main__":
    main()
