"""Planning on a learned control set against the full set (thesis 8.3): the same tasks, k = 25, 50, 100.

For each simulated user (aggressive, cautious, moderate) the control set is the MKSCS of the
lattice whose trajectories are optimal for the user's weights (greedy spanner, refined by the
MILP where it is small enough); every task of the thesis-sized environments (15 x 15 x 8 x 3
states: the three of ``prefleet experiment control-sets`` plus random start-goal pairs) is
planned on the full set ``B`` and on each ``E_k``. Times are CPU seconds of the in-process
planner (compiled bidirectional Dijkstra plus path assembly in Python) with the edge costs of
the weight computed beforehand, as for a batch; the least of 3 plans, so other processes on the
machine distort them little. The compiled search alone is timed too.
``--site warehouse`` plans on the bundled warehouse instead. k = 17 per start (100 over all six
starts, the other reading of the thesis' k) is printed for comparison. The last line is the
median speed-up of the planner at k = 100 per start. Run: ``./dev bench control_sets``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from shared.control_sets.demonstrations import DRIVERS
from shared.control_sets.expansion import ExpansionPlanner
from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.mkscs import solve_mkscs
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.spanning import neighbourhood_graph
from shared.control_sets.style import plan_style, style_planner
from shared.control_sets.trajectories import build_library
from shared.errors import PlanningError
from shared.experiments.control_sets import REPEATS, SearchTimer, environments
from shared.maps.grid import OccupancyGrid
from shared.planning import Pose, Task
from shared.sites.warehouse import WarehouseConfig, generate_warehouse


def scenarios(site: str, extra: int, rng: np.random.Generator) -> list[tuple[OccupancyGrid, list[Task]]]:
    if site == "warehouse":
        wh = generate_warehouse(WarehouseConfig(seed=7, n_tasks=12))
        return [(wh.grid, list(wh.tasks))]
    out = []
    for env in environments():
        tasks = list(env.tasks)
        blocked = env.grid.inflated_blocked_mask(0.3)
        while len(tasks) < len(env.tasks) + extra:
            x0, y0, x1, y1 = (int(v) for v in rng.integers(0, 15, 4))
            free = [not blocked[env.grid.world_to_cell(x + 0.5, y + 0.5)] for x, y in ((x0, y0), (x1, y1))]
            if all(free) and abs(x0 - x1) + abs(y0 - y1) >= 8:
                start = Pose(x0 + 0.5, y0 + 0.5, int(rng.integers(8)), int(rng.integers(3)))
                tasks.append(Task(f"{env.name}-r{len(tasks)}", start, Pose(x1 + 0.5, y1 + 0.5)))
        out.append((env.grid, tasks))
    return out


MEASURES = {
    "expansion": "expansion planner (successors generated and collision-checked per expanded state)",
    "search": "compiled bidirectional search alone on the precomputed lattice",
    "plan": "in-process planner on the precomputed lattice (search and path edges)",
    "result": "the same with a full PlanResult assembled (the measure printed before)",
}


def _least_ms(run: Callable[[], object]) -> float:
    best = np.inf
    for _ in range(REPEATS):
        t0 = time.process_time()
        run()
        best = min(best, time.process_time() - t0)
    return 1000 * best


def plan_ms(
    builder: LatticeBuilder, chosen: np.ndarray, member: np.ndarray, tasks: list[Task], w: np.ndarray
) -> tuple[dict[str, list[float]], int]:
    """Per measure (:data:`MEASURES`) and task the least CPU milliseconds of REPEATS plans (nan where the
    goal cannot be reached), and the lattice's edge count. The edge costs of ``w`` (and the expansion
    planner's primitive costs and swept points) are computed once, untimed, as for a batch."""
    lat = builder.build(chosen, member)
    planner = style_planner(lat)
    costs = lat.edge_costs(w)
    timer = SearchTimer(lat)
    expansion = ExpansionPlanner(builder, chosen, member, w)
    out: dict[str, list[float]] = {m: [] for m in MEASURES}
    nil = np.zeros(0)
    for task in tasks:
        try:
            edges = plan_style(planner, lat, task, w, costs=costs)
        except PlanningError:
            for values in out.values():
                values.append(np.nan)
            continue
        src, dst = planner.resolve_start(task), planner.resolve_goal(task)
        if abs(expansion.plan(task.task_id, src, dst).cost - float(costs[edges].sum())) > 1e-9:
            raise AssertionError(f"{task.task_id}: the expansion planner disagrees with the lattice's optimum")
        out["expansion"].append(_least_ms(lambda: expansion.plan(task.task_id, src, dst)))  # noqa: B023
        out["search"].append(1000 * timer.seconds(src, dst, costs))
        out["plan"].append(_least_ms(lambda: plan_style(planner, lat, task, w, costs=costs)))  # noqa: B023
        out["result"].append(
            _least_ms(lambda: planner.plan_states(task.task_id, sources=src, targets=dst, costs=costs, w=nil))  # noqa: B023
        )
    return out, lat.graph.n_edges


def _ratios(base: list[float], other: list[float]) -> list[float]:
    return [a / b for a, b in zip(base, other, strict=True) if np.isfinite(a) and np.isfinite(b) and b > 0]


def _times(
    builders: list[LatticeBuilder],
    scen: list[tuple[OccupancyGrid, list[Task]]],
    chosen: np.ndarray,
    member: np.ndarray,
    w: np.ndarray,
) -> tuple[dict[str, list[float]], int]:
    out: dict[str, list[float]] = {m: [] for m in MEASURES}
    n_edges = 0
    for b, (_, tasks) in zip(builders, scen, strict=True):
        ms, edges = plan_ms(b, chosen, member, tasks, w)
        n_edges += edges
        for m, values in ms.items():
            out[m] += values
    return out, n_edges


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--extra-tasks", type=int, default=7, help="random tasks added per environment")
    parser.add_argument("--site", choices=("thesis", "warehouse"), default="thesis")
    parser.add_argument("--milp-seconds", type=float, default=10.0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    library = build_library(Neighbourhood(step_m=1.0))
    scen = scenarios(args.site, args.extra_tasks, rng)
    builders = [LatticeBuilder(grid, library) for grid, _ in scen]
    n_tasks = sum(len(t) for _, t in scen)
    print(f"{args.site}: {n_tasks} tasks in {len(scen)} environments; {len(DRIVERS)} users; k = 25, 50, 100")
    for m, text in MEASURES.items():
        print(f"  measure {m}: {text}")
    # 17 per start = 100 connections over all 6 starts: the other reading of the thesis' k, for comparison only
    ks = (17, 25, 50, 100)
    speedups: dict[tuple[str, int], list[float]] = {(m, k): [] for m in MEASURES for k in ks}
    branching: dict[int, list[float]] = {k: [] for k in ks}
    edge_ratio: dict[int, list[float]] = {k: [] for k in ks}
    for user in DRIVERS:
        w = np.asarray(user.weights)
        graph = neighbourhood_graph(library, w)
        full = np.isfinite(graph.cost)
        per_start = full.reshape(graph.n_starts, -1).sum(axis=1)
        base, base_edges = _times(builders, scen, full, graph.member, w)
        upper = None
        line = [
            f"{user.name}: B {int(full.sum())} connections ({int(per_start.min())}-{int(per_start.max())} per start), "
            f"median {np.nanmedian(base['expansion']):.1f} ms expansion, {np.nanmedian(base['plan']):.2f} ms plan"
        ]
        for k in ks:
            sol = solve_mkscs(graph, k, time_limit_s=args.milp_seconds, max_variables=60_000, upper=upper)
            upper = sol.greedy_threshold
            ms, edges = _times(builders, scen, sol.chosen, graph.member, w)
            for m in MEASURES:
                speedups[m, k] += _ratios(base[m], ms[m])
            chosen_per_start = sol.chosen.reshape(graph.n_starts, -1).sum(axis=1)
            branching[k].append(float(per_start.sum() / chosen_per_start.sum()))
            edge_ratio[k].append(edges / base_edges)
            fast = {m: statistics.median(_ratios(base[m], ms[m])) for m in ("expansion", "plan")}
            line.append(
                f"k={k} ({sol.method}, tau {sol.t_error:.2f}) speed-up {fast['expansion']:.1f}x expansion, "
                f"{fast['plan']:.1f}x plan"
            )
        print("; ".join(line))
    for k in ks:
        note = " (100 connections over all starts)" if k == 17 else ""
        parts = ", ".join(f"{m} {statistics.median(speedups[m, k]):.1f}x" for m in MEASURES)
        print(
            f"k = {k} per start{note}: median speed-up over {len(speedups['plan', k])} plans: {parts}; "
            f"|B| / |E| per start {statistics.mean(branching[k]):.1f}, "
            f"edges B / E {1 / statistics.mean(edge_ratio[k]):.1f}"
        )
    print(
        f"speed-up at k = 100 (expansion planner): {statistics.median(speedups['expansion', 100]):.1f}x "
        "(target >= 10x; thesis: at least 10x)"
    )


if __name__ == "__main__":
    main()
