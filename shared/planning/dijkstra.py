"""In-process planner: Dijkstra (thesis 3.1: A* gains nothing when rule weights can make
edge costs arbitrarily small) through ``scipy.sparse.csgraph``, compiled code per plan.

For weights ``w`` the edge costs are ``c = t + Phi w`` (thesis eq. 4.2), recomputed with
one sparse mat-vec; the CSR structure of the graph is reused as is. Parallel edges stay in
the matrix and csgraph uses the cheapest, as the multigraph shortest path requires.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from shared.errors import InvalidInput, PlanningError
from shared.lattice.graph import MotionGraph
from shared.planning.task import PlanResult, Pose, Task
from shared.rules.features import FeatureMatrix

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class InProcessPlanner:
    """Shortest paths on one motion graph with one feature matrix, for any weights."""

    def __init__(self, graph: MotionGraph, features: FeatureMatrix) -> None:
        if features.phi.shape[0] != graph.n_edges:
            raise InvalidInput("features", f"a matrix with one row per edge ({graph.n_edges})", features.phi.shape)
        self.graph = graph
        self.features = features
        self._phi = features.phi.tocsr()

    @property
    def dim(self) -> int:
        return self.features.dim

    # -- weights and tasks ---------------------------------------------------------------
    def edge_costs(self, w: npt.ArrayLike) -> FloatArray:
        """``c(e) = t(e) + Phi[e] . w``; refuses weights that make an edge cost <= 0 or NaN."""
        wv = np.asarray(w, dtype=np.float64)
        if wv.shape != (self.dim,):
            raise InvalidInput("weights", f"a vector of {self.dim} constraint weights", wv.shape)
        if np.isnan(wv).any() or np.isneginf(wv).any():
            raise InvalidInput("weights", "numbers (or +inf for a hard penalty), not NaN or -inf")
        with np.errstate(invalid="ignore"):
            costs = self.graph.edge_duration + self._phi @ np.where(np.isinf(wv), 0.0, wv)
            if np.isinf(wv).any():
                hard = (self._phi[:, np.isinf(wv)] > 0).sum(axis=1).A1 > 0
                costs = np.where(hard, np.inf, costs)
        if not bool((costs > 0).all()):
            raise InvalidInput("weights", "weights within the bounds [l, u], so that every edge cost is positive")
        return np.asarray(costs, dtype=np.float64)

    def resolve_start(self, task: Task) -> IntArray:
        return self._resolve(task, task.start, "start", default_speed=0)

    def resolve_goal(self, task: Task) -> IntArray:
        return self._resolve(task, task.goal, "goal", default_speed=None)

    def _resolve(self, task: Task, pose: Pose, which: str, default_speed: int | None) -> IntArray:
        g = self.graph
        if g.kind == "abstract":
            vertex = int(pose.x)
            if pose.x != vertex or not 0 <= vertex < g.n_states:
                raise PlanningError(f"task {task.task_id}: {which} vertex {pose.x!r} is not a vertex of the graph")
            return np.array([vertex], dtype=np.int64)
        pos = g.nearest_position(pose.x, pose.y)
        if pos < 0:
            raise PlanningError(
                f"task {task.task_id}: {which} ({pose.x:.2f}, {pose.y:.2f}) m is inside an obstacle "
                "(inflated by the robot footprint) or off the map"
            )
        speed = pose.speed if pose.speed is not None else default_speed
        if g.n_speeds == 1:
            speed = None
        heading = pose.heading if g.n_headings > 1 else None
        return g.states_at_position(pos, heading, speed)

    # -- planning ------------------------------------------------------------------------
    def plan_states(
        self,
        task_id: str,
        *,
        sources: IntArray,
        targets: IntArray,
        costs: FloatArray,
        w: FloatArray,
        limit: float = np.inf,
    ) -> PlanResult:
        """Cheapest path from any source state to any target state for precomputed edge costs."""
        g = self.graph
        matrix = sp.csr_matrix((costs, g.edge_dst, g.indptr), shape=(g.n_states, g.n_states))
        dist, pred, _ = dijkstra(
            matrix, directed=True, indices=sources, return_predecessors=True, min_only=True, limit=limit
        )
        goal = int(targets[np.argmin(dist[targets])])
        if not np.isfinite(dist[goal]):
            if np.isfinite(limit):  # the bound was too tight (cannot happen for a valid bound)
                return self.plan_states(task_id, sources=sources, targets=targets, costs=costs, w=w)
            raise PlanningError(f"task {task_id}: the goal is unreachable from the start")
        chain = [goal]
        while pred[chain[-1]] >= 0:
            chain.append(int(pred[chain[-1]]))
        states = np.array(chain[::-1], dtype=np.int64)
        edges = np.empty(states.size - 1, dtype=np.int64)
        for k in range(states.size - 1):
            lo, hi = g.indptr[states[k]], g.indptr[states[k] + 1]
            cand = lo + np.nonzero(g.edge_dst[lo:hi] == states[k + 1])[0]
            edges[k] = cand[np.argmin(costs[cand])]
        durations = g.edge_duration[edges]
        phi = np.asarray(self._phi[edges].sum(axis=0), dtype=np.float64).ravel()
        travel = float(durations.sum())
        finite_w = np.where(phi > 0, w, 0.0)
        return PlanResult(
            task_id=task_id,
            states=states,
            edges=edges,
            primitives=g.edge_primitive[edges].astype(np.int64),
            arrival=np.concatenate([[0.0], np.cumsum(durations)]),
            travel_time=travel,
            phi=phi,
            cost=travel + float(phi @ finite_w),
        )

    def plan(self, task: Task, w: npt.ArrayLike) -> PlanResult:
        """The optimal path of one task for weights ``w`` (thesis eq. 4.2)."""
        wv = np.asarray(w, dtype=np.float64)
        return self.plan_states(
            task.task_id,
            sources=self.resolve_start(task),
            targets=self.resolve_goal(task),
            costs=self.edge_costs(wv),
            w=wv,
        )

    def plan_batch(self, tasks: Sequence[Task], weights: npt.NDArray[np.float64]) -> list[list[PlanResult]]:
        """All tasks for all weight rows. Edge costs are computed once per weight; from the second
        weight on, each task's previous optimum evaluated under the new weights bounds the
        search (``limit``), so Dijkstra stops expanding beyond the cost that is already known."""
        wm = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        if wm.ndim != 2 or wm.shape[1] != self.dim:
            raise InvalidInput("weights", f"an m x {self.dim} matrix of weight vectors", wm.shape)
        ends = [(self.resolve_start(t), self.resolve_goal(t)) for t in tasks]
        out: list[list[PlanResult]] = []
        previous: list[PlanResult | None] = [None] * len(tasks)
        for w in wm:
            costs = self.edge_costs(w)
            row = []
            for j, (task, (src, dst)) in enumerate(zip(tasks, ends, strict=True)):
                prev = previous[j]
                limit = np.inf
                if prev is not None:
                    bound = float(costs[prev.edges].sum())
                    limit = bound * (1 + 1e-9) + 1e-9 if np.isfinite(bound) else np.inf
                res = self.plan_states(task.task_id, sources=src, targets=dst, costs=costs, w=w, limit=limit)
                previous[j] = res
                row.append(res)
            out.append(row)
        return out
