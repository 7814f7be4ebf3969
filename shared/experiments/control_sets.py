"""Thesis 8.3: control sets learned from demonstrations, trained in one environment, tested in two.

Set-up (8.3): environments of 15 x 15 lattice positions (1 m apart) x 8 headings x 3 speeds =
5,400 states with obstacles; the neighbourhood of :class:`~shared.control_sets.Neighbourhood`
(x 1..4, y -3..3, 672 connections per start); the aggressive, cautious and moderate users of
:data:`~shared.control_sets.DRIVERS` (demonstration noise sigma = 0.1, assumed 0.05). Per trial
and user: three demonstrations in the training environment, ``w_hat`` from 10 prior samples
(eq. 8.11), an MKSCS for every ``k``; a naive weight ``w ~ U[0, 1]^3`` gets the same treatment.
Every task of every environment is then planned with the full set ``(B, w)`` and with each
``(E_k, w)``; its error is ``u(P, w*) / c*(w*)`` (eq. 8.8 per task, the thesis' "t-error" of
Figures 8.3-8.5), ``c*(w*)`` the user's optimum on ``(B, w*)``, and the speed-up is the planning
time on ``B`` over that on ``E_k``: CPU time of the in-process planner on the precomputed
lattice (compiled bidirectional Dijkstra and the path's edges) with the edge costs of the weight
computed beforehand, as for a batch. ``./dev bench control_sets`` also times a planner that
expands states by the control set's primitives (:mod:`shared.control_sets.expansion`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.control_sets.demonstrations import DRIVERS, Demonstration, SimulatedDriver, path_poses, posterior_mean
from shared.control_sets.lattice import LatticeBuilder, StyleLattice
from shared.control_sets.learning import full_lattice, plan_style, style_planner
from shared.control_sets.mkscs import ControlSetSolution, solve_mkscs
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.spanning import neighbourhood_graph
from shared.control_sets.trajectories import TrajectoryLibrary, build_library
from shared.errors import PlanningError
from shared.maps.grid import OCCUPIED, OccupancyGrid
from shared.planning import Pose, Task
from shared.planning._dijkstra import search
from shared.planning.accuracy import weight_error

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
SIZE_M, RESOLUTION_M = 15.0, 0.25
REPEATS = 3  # plans timed per task and lattice
# obstacles (x0, y0, x1, y1) in metres and tasks (start x, y, heading index, speed level; goal x, y)
LAYOUTS: dict[
    str, tuple[list[tuple[float, float, float, float]], list[tuple[float, float, int, int, float, float]]]
] = {
    "training": (
        [(3.0, 5.0, 10.0, 7.0), (10.0, 10.0, 12.0, 15.0), (0.0, 10.0, 4.0, 11.0)],
        [(7.5, 0.5, 2, 2, 1.5, 13.5), (0.5, 2.5, 0, 1, 13.5, 7.5), (14.5, 13.5, 4, 0, 5.5, 1.5)],
    ),
    "test-1": (
        [(5.0, 3.0, 7.0, 11.0), (9.0, 7.0, 15.0, 9.0)],
        [(1.5, 1.5, 1, 2, 13.5, 13.5), (13.5, 3.5, 4, 1, 2.5, 12.5), (8.5, 13.5, 6, 0, 11.5, 1.5)],
    ),
    "test-2": (
        [(2.0, 9.0, 9.0, 11.0), (9.0, 3.0, 11.0, 8.0), (12.0, 11.0, 15.0, 12.0)],
        [(0.5, 0.5, 0, 2, 14.5, 14.5), (5.5, 14.5, 6, 1, 13.5, 1.5), (14.5, 6.5, 3, 0, 0.5, 6.5)],
    ),
}


@dataclass(frozen=True)
class Environment:
    """A 15 m x 15 m map with obstacles and its start-goal tasks."""

    name: str
    grid: OccupancyGrid
    tasks: tuple[Task, ...]


def environments() -> tuple[Environment, ...]:
    """The training environment and the two test environments (obstacles inflated by 0.3 m when planned)."""
    n = round(SIZE_M / RESOLUTION_M)
    out = []
    for name, (blocks, tasks) in LAYOUTS.items():
        cells = np.zeros((n, n), dtype=np.int8)
        for x0, y0, x1, y1 in blocks:
            cells[
                round(y0 / RESOLUTION_M) : round(y1 / RESOLUTION_M), round(x0 / RESOLUTION_M) : round(x1 / RESOLUTION_M)
            ] = OCCUPIED
        ts = tuple(
            Task(f"{name}-{i + 1}", Pose(sx, sy, h, v), Pose(gx, gy)) for i, (sx, sy, h, v, gx, gy) in enumerate(tasks)
        )
        out.append(Environment(name, OccupancyGrid(cells, RESOLUTION_M, name=name), ts))
    return tuple(out)


@dataclass(frozen=True)
class Setup:
    """What one run varies; the defaults are the thesis'."""

    trials: int = 40
    ks: tuple[int, ...] = (25, 50, 100)
    samples: int = 10
    sigma: float = 0.1
    sigma_hat: float = 0.05
    milp_seconds: float = 10.0
    milp_max_variables: int = 60_000
    seed: int = 1


@dataclass
class TrialResult:
    """Rows of one (trial, user): task errors and times, control sets, the estimate."""

    tasks: list[dict[str, Any]] = field(default_factory=list)
    sets: list[dict[str, Any]] = field(default_factory=list)
    estimate: dict[str, Any] = field(default_factory=dict)
    demonstrations: list[Demonstration] = field(default_factory=list)
    paths: dict[str, FloatArray] = field(default_factory=dict)  # label -> poses (first training task)


class SearchTimer:
    """CPU seconds of the compiled bidirectional search alone on one lattice (least of :data:`REPEATS`)."""

    def __init__(self, lattice: StyleLattice) -> None:
        g = lattice.graph
        self.graph = g
        self.rev_edge = np.argsort(g.edge_dst, kind="stable").astype(np.int64)
        in_degree = np.bincount(g.edge_dst, minlength=g.n_states)
        self.rev_indptr = np.concatenate([[0], np.cumsum(in_degree)]).astype(np.int64)
        self._pf = np.empty(g.n_states, dtype=np.int64)
        self._pb = np.empty(g.n_states, dtype=np.int64)

    def seconds(self, sources: IntArray, targets: IntArray, costs: FloatArray) -> float:
        """CPU seconds (``time.process_time``) of the search from ``sources`` to ``targets``, least of REPEATS.

        Parameters
        ----------
        sources, targets : int arrays
            State ids of the task's start and goal states.
        costs : array (edges,)
            Edge costs ``c(e) = phi(T_e) . w`` (eq. 8.1) of the planned weight on this lattice.

        Returns
        -------
        float
            The fastest of :data:`REPEATS` runs, seconds.
        """
        g, best = self.graph, np.inf
        for _ in range(REPEATS):
            t0 = time.process_time()
            search(
                g.indptr,
                g.edge_dst,
                self.rev_indptr,
                self.rev_edge,
                g.edge_src,
                costs,
                sources,
                targets,
                self._pf,
                self._pb,
                np.inf,
            )
            best = min(best, time.process_time() - t0)
        return best


class Experiment:
    """Thesis 8.3 (module docstring); builders and the users' optima are shared across trials."""

    def __init__(self, setup: Setup, library: TrajectoryLibrary | None = None) -> None:
        self.setup = setup
        self.library = library or build_library(Neighbourhood(step_m=1.0))
        self.envs = environments()
        self.builders = {e.name: LatticeBuilder(e.grid, self.library) for e in self.envs}
        self._optimum: dict[tuple[str, str], list[tuple[float, FloatArray, FloatArray]]] = {}

    @property
    def training(self) -> Environment:
        return self.envs[0]

    def _plans(
        self, env: Environment, lattice: StyleLattice, w: FloatArray
    ) -> list[tuple[IntArray | None, float, float]]:
        """Per task: edges of the path minimising ``phi . w`` (None if unreachable) and the least CPU
        seconds of :data:`REPEATS` plans (search and path edges) and of as many runs of the compiled
        search alone. The edge costs are computed once per lattice, outside the timing, as the
        in-process planner does for a batch."""
        planner = style_planner(lattice)
        costs = lattice.edge_costs(w)
        timer = SearchTimer(lattice)
        out: list[tuple[IntArray | None, float, float]] = []
        for task in env.tasks:
            try:
                edges: IntArray | None = plan_style(planner, lattice, task, w, costs=costs)
            except PlanningError:
                out.append((None, np.nan, np.nan))
                continue
            best = np.inf
            for _ in range(REPEATS):
                t0 = time.process_time()
                plan_style(planner, lattice, task, w, costs=costs)
                best = min(best, time.process_time() - t0)
            src, dst = planner.resolve_start(task), planner.resolve_goal(task)
            out.append((edges, best, timer.seconds(src, dst, costs)))
        return out

    def optimum(self, user: SimulatedDriver, env: Environment) -> list[tuple[float, FloatArray, FloatArray]]:
        """Per task of ``env``: the user's optimal cost ``c*(w*)``, its features and poses on ``(B, w*)``."""
        key = (user.name, env.name)
        if key not in self._optimum:
            w = np.asarray(user.weights)
            lat = full_lattice(self.builders[env.name], w)
            planner = style_planner(lat)
            costs = lat.edge_costs(w)
            rows = []
            for task in env.tasks:
                e = plan_style(planner, lat, task, w, costs=costs)
                start = lat.graph.state_xy(planner.resolve_start(task)[:1])[0]
                rows.append(
                    (float(lat.features[e].sum(axis=0) @ w), lat.features[e].sum(axis=0), path_poses(lat, e, start))
                )
            self._optimum[key] = rows
        return self._optimum[key]

    def _predict(self, w: FloatArray, tasks: tuple[Task, ...]) -> FloatArray:
        lat = full_lattice(self.builders[self.training.name], w)
        planner = style_planner(lat)
        costs = lat.edge_costs(w)
        return np.stack([lat.features[plan_style(planner, lat, t, w, costs=costs)].sum(axis=0) for t in tasks])

    def trial(self, user: SimulatedDriver, trial: int) -> TrialResult:
        """One trial of one user (module docstring)."""
        s = self.setup
        rng = np.random.default_rng([s.seed, trial, [d.name for d in DRIVERS].index(user.name)])
        out = TrialResult()
        train = self.training
        for task, (_, f_opt, poses) in zip(train.tasks, self.optimum(user, train), strict=True):
            out.demonstrations.append(user.demonstrate(f_opt, task.start, task.goal, poses, rng))
        w_s = rng.uniform(0.0, 1.0, (s.samples, 3))
        pred = np.stack([self._predict(w, train.tasks) for w in w_s])
        obs = np.stack([d.features for d in out.demonstrations])
        est = posterior_mean(w_s, pred, obs, s.sigma_hat, "joint")
        avg = posterior_mean(w_s, pred, obs, s.sigma_hat, "average")
        w_user = np.asarray(user.weights)
        naive = rng.uniform(0.0, 1.0, 3)
        out.estimate = {
            "trial": trial,
            "user": user.name,
            "w_hat": est.weights.round(4).tolist(),
            "naive": naive.round(4).tolist(),
            "weight_error": weight_error(est.weights, w_user),
            "weight_error_average": weight_error(avg.weights, w_user),
            "weight_error_naive": weight_error(naive, w_user),
            "effective_samples": est.effective_samples,
        }
        for method, w in (("learned", est.weights), ("naive", naive)):
            self._method(out, user, trial, method, w)
        return out

    def _method(self, out: TrialResult, user: SimulatedDriver, trial: int, method: str, w: FloatArray) -> None:
        graph = neighbourhood_graph(self.library, w)
        sets: dict[int, ControlSetSolution] = {}
        upper = None
        for k in sorted(self.setup.ks):
            sol = solve_mkscs(
                graph,
                k,
                time_limit_s=self.setup.milp_seconds,
                max_variables=self.setup.milp_max_variables,
                upper=upper,
            )
            sets[k], upper = sol, sol.greedy_threshold
            out.sets.append(
                {
                    "trial": trial,
                    "user": user.name,
                    "method": method,
                    "k": k,
                    "t_error": sol.t_error,
                    "greedy_t_error": sol.greedy_t_error,
                    "cover_t_error": sol.cover_t_error,
                    "bound": sol.bound,
                    "gap": sol.gap,
                    "solver": sol.method,
                    "status": sol.status,
                    "seconds": sol.seconds,
                    "variables": sol.variables,
                }
            )
        w_user = np.asarray(user.weights)
        base = {"trial": trial, "user": user.name, "method": method}
        for env in self.envs:
            builder = self.builders[env.name]
            lattices: dict[int, StyleLattice] = {0: builder.build(np.isfinite(graph.cost), graph.member)}
            for k, sol in sets.items():
                if sol.size:
                    lattices[k] = builder.build(sol.chosen, graph.member)
                else:  # nothing within k reached every box state (sets.csv says so): no path
                    out.tasks += [
                        {
                            **base,
                            "environment": env.name,
                            "task": t.task_id,
                            "k": k,
                            "error": np.inf,
                            "plan_ms": np.nan,
                            "search_ms": np.nan,
                            "edges": 0,
                        }
                        for t in env.tasks
                    ]
            best = self.optimum(user, env)
            for k, lat in lattices.items():
                for i, (e, seconds, search_s) in enumerate(self._plans(env, lat, w)):
                    ratio = np.inf if e is None else float(lat.features[e].sum(axis=0) @ w_user) / best[i][0]
                    task_id, edges = env.tasks[i].task_id, lat.graph.n_edges
                    out.tasks.append(
                        {
                            **base,
                            "environment": env.name,
                            "task": task_id,
                            "k": k,
                            "error": ratio,
                            "plan_ms": 1000 * seconds,
                            "search_ms": 1000 * search_s,
                            "edges": edges,
                        }
                    )
                    if env is self.training and i == 0 and method == "learned" and k in (0, min(self.setup.ks)):
                        start = lat.graph.state_xy(style_planner(lat).resolve_start(env.tasks[0])[:1])[0]
                        out.paths[f"{user.name} (E, w_hat) k={k}" if k else f"{user.name} (B, w_hat)"] = (
                            np.zeros((0, 5)) if e is None else path_poses(lat, e, start)
                        )
