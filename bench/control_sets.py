"""Planning on a learned control set against the full set (thesis 8.3): the same tasks, k = 25, 50, 100.

For each simulated user (aggressive, cautious, moderate) the control set is the MKSCS of the
lattice whose trajectories are optimal for the user's weights (greedy spanner, refined by the
MILP where it is small enough); every task of the thesis-sized environments (15 x 15 x 8 x 3
states: the three of ``prefleet experiment control-sets`` plus random start-goal pairs) is
planned on the full set ``B`` and on each ``E_k``. Times are CPU seconds of the in-process
planner (compiled bidirectional Dijkstra plus path assembly), the least of 5 plans, so other
processes on the machine do not distort them. ``--site warehouse`` plans on the bundled
warehouse instead. k = 17 per start (100 over all six starts, the other reading of the thesis' k) is printed for
comparison. The last line is the median speed-up at k = 100 per start. Run: ``./dev bench control_sets``.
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
from shared.experiments.control_sets import environments
from shared.maps.grid import OccupancyGrid
from shared.planning import Pose, Task
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

REPEATS = 5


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
) -> list[float]:
    """Least CPU milliseconds of REPEATS plans per task (nan where the goal cannot be reached)."""
    lat = builder.build(chosen, member)
    planner = style_planner(lat)
    out = []
    for task in tasks:
        best = np.inf
        for _ in range(REPEATS):
            t0 = time.process_time()
            try:
                plan_style(planner, lat, task, w)
            except PlanningError:
                best = np.nan
                break
            best = min(best, time.process_time() - t0)
        out.append(1000 * best)
    return out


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
    for user in DRIVERS:
        w = np.asarray(user.weights)
        graph = neighbourhood_graph(library, w)
        full = np.isfinite(graph.cost)
        base = [
            m for b, (_, tasks) in zip(builders, scen, strict=True) for m in plan_ms(b, full, graph.member, tasks, w)
        ]
        upper = None
        line = [f"{user.name}: B {int(full.sum())} connections, median {np.nanmedian(base):.2f} ms"]
        for k in speedups:
            sol = solve_mkscs(graph, k, time_limit_s=args.milp_seconds, max_variables=60_000, upper=upper)
            upper = sol.greedy_threshold
            ms = [
                m
                for b, (_, tasks) in zip(builders, scen, strict=True)
                for m in plan_ms(b, sol.chosen, graph.member, tasks, w)
            ]
            ratio = [a / b for a, b in zip(base, ms, strict=True) if np.isfinite(a) and np.isfinite(b) and b > 0]
            speedups[k] += ratio
            line.append(
                f"k={k} ({sol.method}, tau {sol.t_error:.2f}) median {np.nanmedian(ms):.2f} ms, "
                f"speed-up {statistics.median(ratio):.1f}x"
            )
        print("; ".join(line))
    for k, values in speedups.items():
        note = " (100 connections over all starts)" if k == 17 else ""
        print(f"k = {k} per start{note}: median speed-up {statistics.median(values):.1f}x over {len(values)} plans")
    print(f"speed-up at k = 100: {statistics.median(speedups[100]):.1f}x (target >= 10x; thesis: at least 10x)")


if __name__ == "__main__":
    main()
