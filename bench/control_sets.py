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

import numpy as np

from shared.control_sets.demonstrations import DRIVERS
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


def plan_ms(
    builder: LatticeBuilder, chosen: np.ndarray, member: np.ndarray, tasks: list[Task], w: np.ndarray
) -> tuple[list[float], list[float]]:
    """Per task the least CPU milliseconds of REPEATS plans, and of the compiled search alone (nan where the
    goal cannot be reached); the edge costs of ``w`` are computed once, untimed, as for a batch."""
    lat = builder.build(chosen, member)
    planner = style_planner(lat)
    costs = lat.edge_costs(w)
    timer = SearchTimer(lat)
    plans, searches = [], []
    for task in tasks:
        try:
            plan_style(planner, lat, task, w, costs=costs)
        except PlanningError:
            plans.append(np.nan)
            searches.append(np.nan)
            continue
        best = np.inf
        for _ in range(REPEATS):
            t0 = time.process_time()
            plan_style(planner, lat, task, w, costs=costs)
            best = min(best, time.process_time() - t0)
        plans.append(1000 * best)
        searches.append(1000 * timer.seconds(planner.resolve_start(task), planner.resolve_goal(task), costs))
    return plans, searches


def _ratios(base: list[float], other: list[float]) -> list[float]:
    return [a / b for a, b in zip(base, other, strict=True) if np.isfinite(a) and np.isfinite(b) and b > 0]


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
    # 17 per start = 100 connections over all 6 starts: the other reading of the thesis' k, for comparison only
    speedups: dict[int, list[float]] = {17: [], 25: [], 50: [], 100: []}
    search_speedups: dict[int, list[float]] = {k: [] for k in speedups}
    for user in DRIVERS:
        w = np.asarray(user.weights)
        graph = neighbourhood_graph(library, w)
        full = np.isfinite(graph.cost)
        base = [plan_ms(b, full, graph.member, tasks, w) for b, (_, tasks) in zip(builders, scen, strict=True)]
        base_plan, base_search = [m for p, _ in base for m in p], [m for _, q in base for m in q]
        upper = None
        line = [f"{user.name}: B {int(full.sum())} connections, median {np.nanmedian(base_plan):.2f} ms"]
        for k in speedups:
            sol = solve_mkscs(graph, k, time_limit_s=args.milp_seconds, max_variables=60_000, upper=upper)
            upper = sol.greedy_threshold
            runs = [
                plan_ms(b, sol.chosen, graph.member, tasks, w) for b, (_, tasks) in zip(builders, scen, strict=True)
            ]
            ms = [m for p, _ in runs for m in p]
            speedups[k] += _ratios(base_plan, ms)
            search_speedups[k] += _ratios(base_search, [m for _, q in runs for m in q])
            line.append(
                f"k={k} ({sol.method}, tau {sol.t_error:.2f}) median {np.nanmedian(ms):.2f} ms, "
                f"speed-up {statistics.median(_ratios(base_plan, ms)):.1f}x"
            )
        print("; ".join(line))
    for k, values in speedups.items():
        note = " (100 connections over all starts)" if k == 17 else ""
        print(
            f"k = {k} per start{note}: median speed-up {statistics.median(values):.1f}x over {len(values)} plans "
            f"(the compiled search alone: {statistics.median(search_speedups[k]):.1f}x)"
        )
    print(f"speed-up at k = 100: {statistics.median(speedups[100]):.1f}x (target >= 10x; thesis: at least 10x)")


if __name__ == "__main__":
    main()
