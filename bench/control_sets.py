"""Planning on a learned control set against the full set (thesis 8.3): the same tasks, k = 25, 50, 100.

For each simulated user (aggressive, cautious, moderate) the control set is the MKSCS of the
lattice whose trajectories are optimal for the user's weights (the lower of the greedy and the
set-cover spanner, refined by the MILP where it is small enough); every task of the
thesis-sized environments (15 x 15 x 8 x 3 states: the three of ``prefleet experiment
control-sets`` plus random start-goal pairs) is planned on the full set ``B`` and on each
``E_k``. Times are CPU seconds, the least of 3 plans, all measured in this one process, under
four measures (:data:`MEASURES`):

- ``expansion``: :class:`~shared.control_sets.expansion.ExpansionPlanner`, a lattice planner
  that has not precomputed the graph: expanding a state generates every primitive of its
  heading and speed, translated to its position and collision-checked (65 swept points), so
  its work is (states expanded) x (primitives per state), the branching factor thesis 8 names.
  Its optimum is checked against the precomputed lattice's on every task.
- ``search``: the compiled bidirectional Dijkstra alone on the precomputed lattice, whose edges
  were collision-checked when it was built; a scanned edge costs a memory read.
- ``plan``: the in-process planner on that lattice (search plus the path's edges in Python).
- ``result``: the same with a full ``PlanResult`` (rule features, poses), the measure printed
  before; its fixed ~0.4 ms per plan is not search work.

Edge and primitive costs of the weight are computed once per lattice, untimed, as for a batch.
Speed-ups are medians of per-task ratios ``t(B) / t(E_k)``; the last columns give the ratios that
bound them: connections per start ``|B| / |E|`` (the branching factor, which bounds the expansion
planner's speed-up up to the ratio of states expanded) and edges of the lattices.
``--count`` prints the searches' work (states settled, edges scanned, heap pushes, states
expanded, primitives generated) instead, from a plain-Python replica of both searches.
``--site warehouse`` plans on the bundled warehouse instead. ``--family unlimited`` builds the
trajectories without acceleration limits (:data:`FAMILIES`: only no cusp, no reversing and the top
speed remain), which leaves about 658 of the 672 connections per start, the size of the thesis'
``B`` ("up to 672"), instead of the 307-403 the experiment's limits leave. k = 17 per start (100 over all six
starts, the other reading of the thesis' k) is printed for comparison. The last line is the
median speed-up of the expansion planner at k = 100 per start. Run: ``./dev bench control_sets``.
"""

from __future__ import annotations

import argparse
import heapq
import statistics
import time
from collections.abc import Callable

import numpy as np

from shared.control_sets.demonstrations import DRIVERS
from shared.control_sets.expansion import ExpansionPlanner
from shared.control_sets.lattice import LatticeBuilder, StyleLattice
from shared.control_sets.learning import plan_style, style_planner
from shared.control_sets.mkscs import solve_mkscs
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.spanning import neighbourhood_graph
from shared.control_sets.trajectories import Family, TrajectoryLibrary, build_library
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


# the trajectory families the bench can plan with; "experiment" is the one of `prefleet experiment control-sets`
FAMILIES = {
    "experiment": Family(),
    "unlimited": Family(max_lon_mps2=1e9, max_lat_mps2=1e9),  # no limit binds: the largest peak is ~360 m/s^2
}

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
) -> tuple[dict[str, list[float]], int, list[float]]:
    """Per measure (:data:`MEASURES`) and task the least CPU milliseconds of REPEATS plans (nan where the
    goal cannot be reached), the lattice's edge count and each task's optimal cost ``sum_e phi(T_e) . w``
    on the set (nan where unreachable). The edge costs of ``w`` (and the expansion
    planner's primitive costs and swept points) are computed once, untimed, as for a batch."""
    lat = builder.build(chosen, member)
    planner = style_planner(lat)
    costs = lat.edge_costs(w)
    timer = SearchTimer(lat)
    expansion = ExpansionPlanner(builder, chosen, member, w)
    out: dict[str, list[float]] = {m: [] for m in MEASURES}
    cost: list[float] = []
    nil = np.zeros(0)
    for task in tasks:
        try:
            edges = plan_style(planner, lat, task, w, costs=costs)
        except PlanningError:
            for values in out.values():
                values.append(np.nan)
            cost.append(np.nan)
            continue
        cost.append(float(costs[edges].sum()))
        src, dst = planner.resolve_start(task), planner.resolve_goal(task)
        if abs(expansion.plan(task.task_id, src, dst).cost - float(costs[edges].sum())) > 1e-9:
            raise AssertionError(f"{task.task_id}: the expansion planner disagrees with the lattice's optimum")
        out["expansion"].append(_least_ms(lambda: expansion.plan(task.task_id, src, dst)))  # noqa: B023
        out["search"].append(1000 * timer.seconds(src, dst, costs))
        out["plan"].append(_least_ms(lambda: plan_style(planner, lat, task, w, costs=costs)))  # noqa: B023
        out["result"].append(
            _least_ms(lambda: planner.plan_states(task.task_id, sources=src, targets=dst, costs=costs, w=nil))  # noqa: B023
        )
    return out, lat.graph.n_edges, cost


def _ratios(base: list[float], other: list[float]) -> list[float]:
    return [a / b for a, b in zip(base, other, strict=True) if np.isfinite(a) and np.isfinite(b) and b > 0]


def _times(
    builders: list[LatticeBuilder],
    scen: list[tuple[OccupancyGrid, list[Task]]],
    chosen: np.ndarray,
    member: np.ndarray,
    w: np.ndarray,
) -> tuple[dict[str, list[float]], int, list[float]]:
    out: dict[str, list[float]] = {m: [] for m in MEASURES}
    n_edges, cost = 0, []
    for b, (_, tasks) in zip(builders, scen, strict=True):
        ms, edges, c = plan_ms(b, chosen, member, tasks, w)
        n_edges += edges
        cost += c
        for m, values in ms.items():
            out[m] += values
    return out, n_edges, cost


def search_counts(lat: StyleLattice, costs: np.ndarray, sources: np.ndarray, targets: np.ndarray) -> tuple[int, ...]:
    """The work of one plan, counted by a plain-Python replica of the two searches (same rules as
    the compiled ones): bidirectional Dijkstra on the precomputed lattice (states settled, edges
    scanned, heap pushes) and forward Dijkstra of the expansion planner (states expanded,
    successors generated, i.e. primitives translated and collision-checked)."""
    g = lat.graph
    rev_edge, rev_ptr = g.reverse_index
    dist = [np.full(g.n_states, np.inf), np.full(g.n_states, np.inf)]
    heaps: list[list[tuple[float, int]]] = [[], []]
    for side, states in ((0, sources), (1, targets)):
        for q in states.tolist():
            dist[side][q] = 0.0
            heapq.heappush(heaps[side], (0.0, q))
    mu, settled, scanned, pushes = np.inf, 0, 0, 0
    while True:
        for side in (0, 1):
            while heaps[side] and heaps[side][0][0] > dist[side][heaps[side][0][1]]:
                heapq.heappop(heaps[side])
        if not heaps[0] or not heaps[1] or heaps[0][0][0] + heaps[1][0][0] >= mu:
            break
        side = 0 if heaps[0][0][0] <= heaps[1][0][0] else 1
        key, u = heapq.heappop(heaps[side])
        settled += 1
        edges = range(g.indptr[u], g.indptr[u + 1]) if side == 0 else rev_edge[rev_ptr[u] : rev_ptr[u + 1]].tolist()
        ends = g.edge_dst if side == 0 else g.edge_src
        for e in edges:
            scanned += 1
            nd, v = key + costs[e], int(ends[e])
            if nd < dist[side][v]:
                dist[side][v] = nd
                pushes += 1
                mu = min(mu, nd + dist[1 - side][v])
                heapq.heappush(heaps[side], (nd, v))
    # forward Dijkstra: a state expanded generates every primitive of its offset, kept or not
    conns = lat.library.connections
    offset = (conns.start_heading[lat.connection] + 2 * lat.rotation) * g.n_speeds + conns.start_speed[lat.connection]
    n_prims = np.bincount(offset, minlength=g.states_per_position)
    d, heap, goal = np.full(g.n_states, np.inf), [(0.0, int(q)) for q in sources], {int(q) for q in targets}
    d[sources] = 0.0
    heapq.heapify(heap)
    expanded, generated = 0, 0
    while heap:
        key, u = heapq.heappop(heap)
        if key > d[u]:
            continue
        if u in goal:
            break
        expanded += 1
        generated += int(n_prims[u % g.states_per_position])
        for e in range(g.indptr[u], g.indptr[u + 1]):
            nd, v = key + costs[e], int(g.edge_dst[e])
            if nd < d[v]:
                d[v] = nd
                heapq.heappush(heap, (nd, v))
    return settled, scanned, pushes, expanded, generated


def count_work(
    library: TrajectoryLibrary,
    builders: list[LatticeBuilder],
    scen: list[tuple[OccupancyGrid, list[Task]]],
    milp_seconds: float,
) -> None:
    """Print the work of :func:`search_counts` summed over every reachable task, per user and set."""
    names = ("settled", "scanned", "pushes", "expanded", "generated")
    for user in DRIVERS:
        w = np.asarray(user.weights)
        graph = neighbourhood_graph(library, w)
        sets = {"B": np.isfinite(graph.cost)}
        upper = None
        for k in (17, 25, 50, 100):
            sol = solve_mkscs(graph, k, time_limit_s=milp_seconds, max_variables=60_000, upper=upper)
            upper, sets[f"k={k}"] = sol.greedy_threshold, sol.chosen
        per_task: dict[str, dict[str, tuple[int, ...]]] = {}
        for name, chosen in sets.items():
            per_task[name] = {}
            for b, (_, tasks) in zip(builders, scen, strict=True):
                lat = b.build(chosen, graph.member)
                planner, costs = style_planner(lat), lat.edge_costs(w)
                for task in tasks:
                    try:
                        plan_style(planner, lat, task, w, costs=costs)
                    except PlanningError:
                        continue
                    src, dst = planner.resolve_start(task), planner.resolve_goal(task)
                    per_task[name][task.task_id] = search_counts(lat, costs, src, dst)
        common = set.intersection(*(set(v) for v in per_task.values()))  # tasks reachable on every set
        totals = {name: np.sum([v[t] for t in sorted(common)], axis=0) for name, v in per_task.items()}
        print(f"{user.name}: {len(common)} tasks reachable on every set")
        for name, total in totals.items():
            ratio = totals["B"] / total
            print(
                f"{user.name} {name}: "
                + ", ".join(f"{n} {int(v)} (B / this {r:.1f})" for n, v, r in zip(names, total, ratio, strict=True))
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--extra-tasks", type=int, default=7, help="random tasks added per environment")
    parser.add_argument("--site", choices=("thesis", "warehouse"), default="thesis")
    parser.add_argument("--family", choices=tuple(FAMILIES), default="experiment", help="trajectory family (FAMILIES)")
    parser.add_argument("--milp-seconds", type=float, default=10.0)
    parser.add_argument("--count", action="store_true", help="count the searches' work instead of timing them")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    family = FAMILIES[args.family]
    library = build_library(Neighbourhood(step_m=1.0), family)
    scen = scenarios(args.site, args.extra_tasks, rng)
    builders = [LatticeBuilder(grid, library) for grid, _ in scen]
    n_tasks = sum(len(t) for _, t in scen)
    print(f"{args.site}: {n_tasks} tasks in {len(scen)} environments; {len(DRIVERS)} users; k = 25, 50, 100")
    print(
        f"family {args.family}: max |a_lon| {family.max_lon_mps2:g}, max |a_lat| {family.max_lat_mps2:g} m/s^2; "
        f"{int(library.feasible.any(axis=1).sum())} of {library.connections.count} connections feasible"
    )
    if args.count:
        count_work(library, builders, scen, args.milp_seconds)
        return
    for m, text in MEASURES.items():
        print(f"  measure {m}: {text}")
    # 17 per start = 100 connections over all 6 starts: the other reading of the thesis' k, for comparison only
    ks = (17, 25, 50, 100)
    speedups: dict[tuple[str, int], list[float]] = {(m, k): [] for m in MEASURES for k in ks}
    branching: dict[int, list[float]] = {k: [] for k in ks}
    edge_ratio: dict[int, list[float]] = {k: [] for k in ks}
    t_error: dict[int, list[float]] = {k: [] for k in ks}  # per task: cost on E_k / cost on B (eq. 3.1)
    box_tau: dict[int, list[float]] = {k: [] for k in ks}  # the set's t-error over the neighbourhood box
    for user in DRIVERS:
        w = np.asarray(user.weights)
        graph = neighbourhood_graph(library, w)
        full = np.isfinite(graph.cost)
        per_start = full.reshape(graph.n_starts, -1).sum(axis=1)
        base, base_edges, base_cost = _times(builders, scen, full, graph.member, w)
        upper = None
        line = [
            f"{user.name}: B {int(full.sum())} connections ({int(per_start.min())}-{int(per_start.max())} per start), "
            f"median {np.nanmedian(base['expansion']):.1f} ms expansion, {np.nanmedian(base['plan']):.2f} ms plan"
        ]
        for k in ks:
            sol = solve_mkscs(graph, k, time_limit_s=args.milp_seconds, max_variables=60_000, upper=upper)
            upper = sol.greedy_threshold
            ms, edges, cost = _times(builders, scen, sol.chosen, graph.member, w)
            t_error[k] += _ratios(cost, base_cost)
            box_tau[k].append(sol.t_error)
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
            f"edges B / E {1 / statistics.mean(edge_ratio[k]):.1f}; t-error on the tasks: median "
            f"{statistics.median(t_error[k]):.3f}, mean {statistics.mean(t_error[k]):.3f}, max {max(t_error[k]):.3f}"
            f" (over the box: {', '.join(f'{t:.2f}' for t in box_tau[k])})"
        )
    print(
        f"speed-up at k = 100 (expansion planner): {statistics.median(speedups['expansion', 100]):.1f}x "
        "(target >= 10x; thesis: at least 10x)"
    )


if __name__ == "__main__":
    main()
