"""Why a small control set costs one user more than another (thesis 8.3, Figure 8.4's t-errors).

The MKSCS minimises ``tau(E) = max_{s, j} c^E_s(j) / c^B_s(j)`` over the box (eqs. 3.1, 8.14). This
bench measures, for the three simulated users, the three things that set the tasks' t-error:

1. **The composition penalty.** The cost of one straight connection that changes speed from 0.5
   to 1 m/s over 1, 2, 3 and 4 cells, against constant speed. The acceleration features are
   integrated squares (``J = int a^2 dt``), and changing speed by ``dv`` over a length ``L`` takes
   ``a ~ v dv / L`` for ``T ~ L / v``, so ``J ~ v dv^2 / L``: the same speed change costs about
   four times as much over 1 m as over 4 m. Where the acceleration terms dominate the cost (the
   cautious user), a state that ``B`` reaches with one long smooth trajectory is reached on a
   small ``E`` by shorter ones, each paying for its own speed or heading change.
2. **How far the heuristics' tau is from a better set.** The MKSCS' fallback (the lower-tau set of
   the greedy and the set-cover spanners) and the same set after a swap local search under a time
   budget (each step: for the five worst pairs, the connections whose edge into the pair's state
   would shorten it; swap one of them in for a connection of its start class; keep the swap that
   lowers ``tau``, ties broken by the sum of the 20 largest ratios; stop when none does). The
   share of (start, state) pairs above 1.1 shows whether a few pairs or most of them are far.
3. **What the tasks need.** A set of the ``k`` connections per start that the ``B``-optimal paths
   of random tasks use most (tasks of the experiment's environments, not the experiment's own):
   its task t-error against the MKSCS' and whether it reaches every state of the box (``tau`` is
   ``inf`` when it does not, so it is no MKSCS candidate).

The t-error on a task is the cost of its optimal path on ``E`` over that on ``B``, both under the
user's true weights (the control set's error alone, without the estimate's). Run:
``./dev bench control_set_errors [--ks 25,50,100] [--swap-seconds 30]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import numpy.typing as npt

from shared.control_sets.demonstrations import DRIVERS
from shared.control_sets.lattice import LatticeBuilder, StyleLattice
from shared.control_sets.learning import plan_style, style_planner
from shared.control_sets.mkscs import solve_mkscs
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.spanning import NeighbourhoodGraph, neighbourhood_graph
from shared.control_sets.trajectories import TrajectoryLibrary, build_library
from shared.errors import PlanningError
from shared.experiments.control_sets import environments
from shared.planning import Task

sys.path.insert(0, str(Path(__file__).parent))
from control_sets import scenarios

BoolArray = npt.NDArray[np.bool_]


def composition(library: TrajectoryLibrary, graph: NeighbourhoodGraph) -> str:
    """Costs of the straight connections from (heading 0, 0.5 m/s) over 1..4 cells, at 0.5 and to
    1 m/s, and the composition penalty: (speed change over 1 cell + 3 cells at 1 m/s) / (speed
    change over 4 cells), both ending 4 cells ahead at 1 m/s."""
    c = library.connections

    def cost(start_class: int, dx: int, end_speed: int) -> float:
        straight = (c.cls == start_class) & (c.dy == 0) & (c.end_heading == 0)
        return float(graph.cost[np.nonzero(straight & (c.dx == dx) & (c.end_speed == end_speed))[0][0]])

    parts = [
        label + " / ".join(f"{cost(0, dx, end_speed):.3f}" for dx in range(1, 5))
        for label, end_speed in (("0.5 m/s ", 0), ("0.5 -> 1 m/s ", 1))
    ]
    penalty = (cost(0, 1, 1) + cost(1, 3, 1)) / cost(0, 4, 1)
    return "; ".join(parts) + f"; composition penalty {penalty:.2f}"


def _ratios(graph: NeighbourhoodGraph, chosen: BoolArray) -> npt.NDArray[np.float64]:
    s, j = graph.targets()
    return np.asarray(graph.distances(chosen)[s, j] / graph.reference[s, j], dtype=np.float64)


def swap_search(graph: NeighbourhoodGraph, chosen: BoolArray, seconds: float) -> BoolArray:
    """The local search of the module docstring (point 2), from ``chosen``, for at most ``seconds``."""
    s_all, j_all = graph.targets()
    classes = graph.library.connections.cls

    def score(ch: BoolArray) -> tuple[float, float]:
        r = _ratios(graph, ch)
        return float(r.max()), float(np.sort(r)[-20:].sum())

    current, best_set = score(chosen), chosen.copy()
    started = time.monotonic()
    while time.monotonic() - started < seconds:
        d = graph.distances(best_set)
        ratio = d[s_all, j_all] / graph.reference[s_all, j_all]
        candidates: set[int] = set()
        for w in np.argsort(-ratio, kind="stable")[:5]:
            s, j = int(s_all[w]), int(j_all[w])
            into = graph.rev_edge[graph.rev_indptr[j] : graph.rev_indptr[j + 1]]
            conn = graph.connection[into]
            val = d[s, graph.src[into]] + graph.cost[conn]
            ok = (val < d[s, j] * (1 - 1e-9)) & ~best_set[conn]
            candidates.update(int(b) for b in conn[ok][np.argsort(val[ok], kind="stable")][:4])
        step: tuple[tuple[float, float], BoolArray] | None = None
        for b in sorted(candidates):
            for e in np.nonzero(best_set & (classes == classes[b]))[0]:
                trial = best_set.copy()
                trial[e], trial[b] = False, True
                sc = score(trial)
                if sc < current and (step is None or sc < step[0]):
                    step = (sc, trial)
        if step is None:
            break
        current, best_set = step
    return best_set


def usage_set(
    graph: NeighbourhoodGraph, lattices: list[tuple[StyleLattice, list[Task]]], w: npt.NDArray[np.float64], k: int
) -> BoolArray:
    """The ``k`` connections per start class that the ``B``-optimal paths of ``lattices``' tasks use most."""
    use = np.zeros(graph.cost.size)
    for lattice, tasks in lattices:
        planner, costs = style_planner(lattice), lattice.edge_costs(w)
        for task in tasks:
            try:
                edges = plan_style(planner, lattice, task, w, costs=costs)
            except PlanningError:
                continue
            np.add.at(use, lattice.connection[lattice.graph.edge_primitive[edges]], 1)
    classes = graph.library.connections.cls
    out = np.zeros(graph.cost.size, dtype=np.bool_)
    for s in range(graph.n_starts):
        idx = np.nonzero((classes == s) & np.isfinite(graph.cost) & (use > 0))[0]
        out[idx[np.argsort(-use[idx], kind="stable")][:k]] = True
    return out


def task_errors(
    sites: list[tuple[LatticeBuilder, StyleLattice, list[Task]]],
    graph: NeighbourhoodGraph,
    chosen: BoolArray,
    w: npt.NDArray[np.float64],
) -> list[float]:
    """Cost on ``E`` over cost on ``B`` of every task of ``sites`` (builder, full lattice, tasks), ``inf``
    where ``E`` cannot reach its goal."""
    out = []
    for builder, full, env_tasks in sites:
        sub = builder.build(chosen, graph.member)
        pf, ps = style_planner(full), style_planner(sub)
        cf, cs = full.edge_costs(w), sub.edge_costs(w)
        for task in env_tasks:
            reference = float(full.features[plan_style(pf, full, task, w, costs=cf)].sum(axis=0) @ w)
            try:
                out.append(float(sub.features[plan_style(ps, sub, task, w, costs=cs)].sum(axis=0) @ w) / reference)
            except PlanningError:
                out.append(float("inf"))
    return out


def _mean(values: list[float]) -> str:
    return f"{statistics.mean(values):.3f}" if all(np.isfinite(values)) else "inf"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--ks", default="25,50,100", help="connections per start")
    parser.add_argument("--swap-seconds", type=float, default=30.0, help="budget of the swap local search per set")
    parser.add_argument("--random-tasks", type=int, default=60, help="random tasks per environment for the usage set")
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args()
    ks = [int(k) for k in args.ks.split(",")]
    library = build_library(Neighbourhood(step_m=1.0))
    envs = environments()
    scen = scenarios("thesis", args.random_tasks, np.random.default_rng(args.seed))
    builders = [LatticeBuilder(env.grid, library) for env in envs]
    exp_tasks = [list(env.tasks) for env in envs]
    print(f"{len(envs)} environments, {sum(map(len, exp_tasks))} tasks; usage from {args.random_tasks} random per env")
    print("t-error on the experiment's tasks (training mean, test mean); tau and pairs above 1.1 over the box")
    for user in DRIVERS:
        w = np.asarray(user.weights, dtype=np.float64)
        graph = neighbourhood_graph(library, w)
        fulls = [b.build(np.isfinite(graph.cost), graph.member) for b in builders]
        random_tasks = [(f, tasks[len(env.tasks) :]) for f, env, (_, tasks) in zip(fulls, envs, scen, strict=True)]
        sites = list(zip(builders, fulls, exp_tasks, strict=True))
        print(f"{user.name} {list(user.weights)}: straight over 1 / 2 / 3 / 4 cells: {composition(library, graph)}")
        for k in ks:
            sets = {"mkscs": solve_mkscs(graph, k, max_variables=0).chosen}
            sets["swapped"] = swap_search(graph, sets["mkscs"], args.swap_seconds)
            sets["usage"] = usage_set(graph, random_tasks, w, k)
            parts = []
            for name, chosen in sets.items():
                r = _ratios(graph, chosen)
                err = task_errors(sites, graph, chosen, w)
                n_train = len(exp_tasks[0])
                parts.append(
                    f"{name} tau {r.max():.2f} ({(r > 1.1).mean():.0%} > 1.1, {int(np.isinf(r).sum())} unreached), "
                    f"tasks {_mean(err[:n_train])} / {_mean(err[n_train:])}"
                )
            print(f"  k = {k}: " + "; ".join(parts), flush=True)


if __name__ == "__main__":
    main()
