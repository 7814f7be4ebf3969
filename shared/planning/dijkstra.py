"""In-process planner: shortest paths in compiled code (``_dijkstra.c``, ``_astar.c``), one call per plan.

For weights ``w`` the edge costs are ``c = t + Phi w`` (thesis eq. 4.2), recomputed with
one sparse mat-vec; the CSR structure of the graph is reused as is. When the costs are at
least the lowest the weight bounds allow (every weight in ``[l, u]``), the search is A* guided
by the exact cost-to-goal under those lowest costs (:mod:`shared.planning.guide`: thesis 3.1
plans with Dijkstra because a geometric heuristic is useless when weights make edges arbitrarily
cheap; this one is not geometric). Otherwise it is a bidirectional Dijkstra (from the start
states forwards, from every goal state backwards) that stops as soon as the optimum is certain.
Both record the edge on each state's best label, so parallel edges (the roadmap's speeds) need
no second lookup.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput, PlanningError
from shared.lattice.graph import MotionGraph
from shared.planning._dijkstra import astar_w, search
from shared.planning.guide import GUIDED_GOALS, GoalGuide, floor_costs
from shared.planning.memo import PlanMemo, memo_key
from shared.planning.task import PlanResult, Pose, Task
from shared.rules.features import FeatureMatrix

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class InProcessPlanner:
    """Shortest paths on one motion graph with one feature matrix, for any weights."""

    def __init__(
        self, graph: MotionGraph, features: FeatureMatrix, *, memo: int = 0, guide: bool | GoalGuide = True
    ) -> None:
        if features.phi.shape[0] != graph.n_edges:
            raise InvalidInput("features", f"a matrix with one row per edge ({graph.n_edges})", features.phi.shape)
        self.graph = graph
        self.features = features
        self._phi = features.phi.tocsr()
        # In-edges of every state, for the backward half of the bidirectional search.
        self._rev_edge, self._rev_indptr = graph.reverse_index
        # Optimal paths already found (``memo`` entries; 0 = none): see shared.planning.memo.
        self.memo = PlanMemo(memo)
        # A* heuristics per goal for costs within the weight bounds (``guide=False``: Dijkstra only;
        # a GoalGuide of the same floor, e.g. another version of the spec, is shared).
        floor = self.floor_of(graph, features)
        if isinstance(guide, GoalGuide):
            if not np.array_equal(guide.floor, np.maximum(floor, 0.0)):
                raise InvalidInput("guide", "a guide made for this graph and these weight bounds")
            self.guide = guide
        else:
            self.guide = GoalGuide(
                floor, self._rev_indptr, self._rev_edge, graph.edge_src, capacity=GUIDED_GOALS if guide else 0
            )
        # Phi's rows as int64 CSR arrays, for the A* that costs edges as it reaches them
        self._phi_rows = (
            self._phi.indptr.astype(np.int64),
            self._phi.indices.astype(np.int64),
            np.ascontiguousarray(self._phi.data, dtype=np.float64),
        )
        self._no_phi = (np.zeros(graph.n_edges + 1, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))

    @staticmethod
    def floor_of(graph: MotionGraph, features: FeatureMatrix) -> FloatArray:
        """``c_floor`` of :mod:`shared.planning.guide` for a graph and its features (seconds per edge)."""
        return floor_costs(graph.edge_duration, features.phi.tocsr() @ np.minimum(features.lower, 0.0))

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
        hard_w = np.isinf(wv)
        with np.errstate(invalid="ignore"):
            costs = np.asarray(self._phi @ np.where(hard_w, 0.0, wv), dtype=np.float64)
            costs += self.graph.edge_duration  # in place: one array of edge costs, not two
            if hard_w.any():  # edges with any feature of a hard constraint (Phi's stored entries are > 0)
                costs[self._phi @ hard_w.astype(np.float64) > 0] = np.inf
        if not costs.min(initial=np.inf) > 0:  # NaN is not > 0 either
            raise InvalidInput("weights", "weights within the bounds [l, u], so that every edge cost is positive")
        return np.asarray(costs, dtype=np.float64)

    def guide_goals(self, goals: Sequence[Pose]) -> int:
        """Compute the A* heuristic of each goal pose ahead of its first plan (as many as the guide
        keeps; a pose off the lattice is skipped). Returns the number computed."""
        done = 0
        for pose in goals[: self.guide.capacity]:
            try:
                self.guide.heuristic(self.resolve_goal(Task("guide", pose, pose)))
            except PlanningError:
                continue
            done += 1
        return done

    def resolve_start(self, task: Task) -> IntArray:
        return self._resolve(task, task.start, "start", default_speed=0)

    def resolve_goal(self, task: Task) -> IntArray:
        return self._resolve(task, task.goal, "goal", default_speed=None)

    def _resolve(self, task: Task, pose: Pose, which: str, default_speed: int | None) -> IntArray:
        g = self.graph
        if g.kind == "abstract":
            vertex = int(pose.x)
            if pose.x != vertex or not 0 <= vertex < g.n_states:
                raise PlanningError(
                    f"task {task.task_id}: {which} vertex {pose.x!r} is not a vertex of the graph",
                    task_id=task.task_id,
                    end=which,
                )
            return np.array([vertex], dtype=np.int64)
        pos = g.nearest_position(pose.x, pose.y)
        if pos < 0:
            raise PlanningError(
                f"task {task.task_id}: {which} ({pose.x:.2f}, {pose.y:.2f}) m is inside an obstacle "
                "(inflated by the robot footprint) or off the map",
                task_id=task.task_id,
                end=which,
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
        guided: bool | None = None,
    ) -> PlanResult:
        """Cheapest path from any source state to any target state for precomputed edge costs.

        ``limit`` (seconds of cost) prunes states costlier than a known upper bound on the optimum.
        ``guided``: whether ``costs`` are at least the guide's floor (None: compared here).
        """
        edges, start = self.path_edges(
            task_id, sources=sources, targets=targets, costs=costs, limit=limit, guided=guided
        )
        return self.path_result(task_id, edges, w, start=start)

    def path_edges(
        self,
        task_id: str,
        *,
        sources: IntArray,
        targets: IntArray,
        costs: FloatArray,
        limit: float = np.inf,
        guided: bool | None = None,
    ) -> tuple[IntArray, int]:
        """The search alone: edges of the cheapest path (``min sum_e c(e)``) and its start state, with no
        :class:`PlanResult` assembled (for callers that need only the path, e.g. the motion-feature
        cost of a driving style). A* when ``costs`` are at least the guide's floor (``guided``; None:
        compared here), else bidirectional Dijkstra."""
        g = self.graph
        if self.guide.admits(costs) if guided is None else guided and bool(self.guide.capacity):
            return self._astar(
                task_id, sources, targets, base=costs, phi_rows=self._no_phi, w=np.zeros(0), limit=float(limit)
            )
        pred_fwd = np.empty(g.n_states, dtype=np.int64)
        pred_bwd = np.empty(g.n_states, dtype=np.int64)
        meet = search(
            g.indptr,
            g.edge_dst,
            self._rev_indptr,
            self._rev_edge,
            g.edge_src,
            costs,
            sources,
            targets,
            pred_fwd,
            pred_bwd,
            float(limit),
        )
        return self._walk(task_id, meet, pred_fwd, pred_bwd, limit, sources=sources, targets=targets, costs=costs)

    def _path_cost(self, path: PlanResult, w: FloatArray) -> float:
        """``t(P) + phi(P) . w`` (+inf if the path has a feature of a hard rule)."""
        used = path.phi > 0
        if bool(np.isinf(w[used]).any()):
            return float(np.inf)
        return float(path.travel_time + path.phi[used] @ w[used])

    def _guides(self, w: FloatArray) -> bool:
        """Whether plans for ``w`` may be guided (``w`` within the bounds the guide's floor assumes)."""
        return bool(self.guide.capacity) and self.guide.admits_weights(w, self.features.lower)

    def _guided_edges(
        self, task_id: str, sources: IntArray, targets: IntArray, w: FloatArray, limit: float
    ) -> tuple[IntArray, int]:
        """A* for weights within the bounds, each edge costed from its row of ``Phi`` when reached."""
        wv = np.ascontiguousarray(w, dtype=np.float64)
        return self._astar(
            task_id, sources, targets, base=self.graph.edge_duration, phi_rows=self._phi_rows, w=wv, limit=limit
        )

    def _astar(
        self,
        task_id: str,
        sources: IntArray,
        targets: IntArray,
        *,
        base: FloatArray,
        phi_rows: tuple[IntArray, IntArray, FloatArray],
        w: FloatArray,
        limit: float,
    ) -> tuple[IntArray, int]:
        """The A* kernel: edge cost ``base(e) + sum_k Phi[e, k] w_k`` over ``phi_rows`` (an empty
        ``Phi`` for precomputed costs), guided by the goal's heuristic; a too tight ``limit`` is retried."""
        g = self.graph
        pred = np.empty(g.n_states, dtype=np.int64)
        h = self.guide.heuristic(targets)
        meet, _ = astar_w(g.indptr, g.edge_dst, base, *phi_rows, w, h, sources, targets, pred, limit)
        if meet < 0 and np.isfinite(limit):  # the bound was too tight (cannot happen for a valid bound)
            return self._astar(task_id, sources, targets, base=base, phi_rows=phi_rows, w=w, limit=np.inf)
        return self._walk(task_id, meet, pred, None, np.inf, sources=sources, targets=targets, costs=base)

    def _walk(
        self,
        task_id: str,
        meet: int,
        pred_fwd: IntArray,
        pred_bwd: IntArray | None,
        limit: float,
        *,
        sources: IntArray,
        targets: IntArray,
        costs: FloatArray,
    ) -> tuple[IntArray, int]:
        """The path through ``meet``: back to a start along ``pred_fwd``, on to a goal along
        ``pred_bwd`` (None: ``meet`` is the goal)."""
        g = self.graph
        if meet < 0:
            if np.isfinite(limit):  # the bound was too tight (cannot happen for a valid bound)
                return self.path_edges(task_id, sources=sources, targets=targets, costs=costs)
            raise PlanningError(f"task {task_id}: the goal is unreachable from the start", task_id=task_id, end="goal")
        head: list[int] = []
        state = meet
        while pred_fwd[state] >= 0:
            head.append(int(pred_fwd[state]))
            state = int(g.edge_src[pred_fwd[state]])
        start = state
        tail_edges: list[int] = []
        state = meet
        while pred_bwd is not None and pred_bwd[state] >= 0:
            tail_edges.append(int(pred_bwd[state]))
            state = int(g.edge_dst[pred_bwd[state]])
        return np.array(head[::-1] + tail_edges, dtype=np.int64), start

    def path_result(self, task_id: str, edges: IntArray, w: FloatArray, *, start: int | None = None) -> PlanResult:
        """The :class:`PlanResult` of a path given by its edges (from ``start`` when it has none)."""
        g = self.graph
        if edges.size and not bool(np.all(g.edge_dst[edges[:-1]] == g.edge_src[edges[1:]])):
            raise InvalidInput("edges", "a connected sequence of edges")
        first = int(g.edge_src[edges[0]]) if edges.size else start
        if first is None:
            raise InvalidInput("start", "the start state of a path without edges")
        states = np.concatenate([[first], g.edge_dst[edges]]).astype(np.int64)
        durations = g.edge_duration[edges]
        phi = self.path_phi(edges)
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
            poses=self.poses(states),
        )

    def path_phi(self, edges: IntArray) -> FloatArray:
        """``phi(P) = sum_{e in P} Phi[e]`` (thesis 4.2.1): the stored entries of the path's rows of
        ``Phi``, added in path order (the order and so the rounding of ``ones @ Phi[edges]``), read
        straight from the CSR arrays instead of building the sub-matrix."""
        indptr = self._phi.indptr
        starts = indptr[edges]
        counts = indptr[edges + 1] - starts
        pos = np.repeat(starts - (np.cumsum(counts) - counts), counts) + np.arange(int(counts.sum()))
        return np.bincount(self._phi.indices[pos], weights=self._phi.data[pos], minlength=self.dim).astype(np.float64)

    def poses(self, states: IntArray) -> FloatArray:
        """(n, 4) x m, y m, heading rad, speed m/s of states (empty for abstract graphs)."""
        g = self.graph
        if g.kind == "abstract":
            return np.zeros((0, 4))
        xy = g.state_xy(states)
        heading = g.state_heading(states) * (np.pi / 4) if g.n_headings > 1 else np.zeros(states.size)
        speed = np.asarray(g.speeds_mps)[g.state_speed_level(states)] if g.n_speeds > 1 else np.zeros(states.size)
        return np.column_stack([xy, heading, speed]).astype(np.float64)

    def plan(self, task: Task, w: npt.ArrayLike) -> PlanResult:
        """The optimal path of one task for weights ``w`` (thesis eq. 4.2)."""
        wv = np.asarray(w, dtype=np.float64)
        if wv.shape == (self.dim,) and self._guides(wv):
            src, dst = self.resolve_start(task), self.resolve_goal(task)
            edges, start = self._guided_edges(task.task_id, src, dst, wv, np.inf)
            return self.path_result(task.task_id, edges, wv, start=start)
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
        search (``limit``), so Dijkstra stops expanding beyond the cost that is already known. A task
        already planned for the same weights comes from the memo (``memo`` > 0), and a weight row
        whose tasks are all known computes no edge costs."""
        wm = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        if wm.ndim != 2 or wm.shape[1] != self.dim:
            raise InvalidInput("weights", f"an m x {self.dim} matrix of weight vectors", wm.shape)
        ends = [(self.resolve_start(t), self.resolve_goal(t)) for t in tasks]
        out: list[list[PlanResult]] = []
        previous: list[PlanResult | None] = [None] * len(tasks)
        for w in wm:
            costs: FloatArray | None = None
            guided = self._guides(w)
            row: list[PlanResult] = []
            for j, (task, (src, dst)) in enumerate(zip(tasks, ends, strict=True)):
                key = memo_key(src, dst, w) if self.memo.capacity else b""  # no hashing without a memo
                res = self.memo.get(key, task.task_id)
                if res is None:
                    prev = previous[j]
                    if guided:  # no edge-cost array: A* costs the edges it reaches
                        bound = np.inf if prev is None else self._path_cost(prev, w)
                        limit = bound * (1 + 1e-9) + 1e-9 if np.isfinite(bound) else np.inf
                        edges, start = self._guided_edges(task.task_id, src, dst, w, limit)
                        res = self.path_result(task.task_id, edges, w, start=start)
                    else:
                        if costs is None:
                            costs = self.edge_costs(w)
                        bound = np.inf if prev is None else float(costs[prev.edges].sum())
                        limit = bound * (1 + 1e-9) + 1e-9 if np.isfinite(bound) else np.inf
                        res = self.plan_states(
                            task.task_id, sources=src, targets=dst, costs=costs, w=w, limit=limit, guided=False
                        )
                    self.memo.put(key, res)
                previous[j] = res
                row.append(res)
            out.append(row)
        return out
