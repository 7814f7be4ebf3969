"""Snapping an operator's correction to the motion graph (thesis 9.1: via-points on the map).

The operator clicks via-points ``x_1, ..., x_m`` (map-frame metres). The snapped correction is
the cheapest path under the given weights from the task's start through a state at (the lattice
position nearest) each via-point in order to the goal:

    min over q_1 in S(x_1), ..., q_m in S(x_m) of  d(start, q_1) + d(q_1, q_2) + ... + d(q_m, goal),

with ``S(x)`` all states (headings, speeds) at ``x`` and ``d`` the shortest-path cost with edge
costs ``c(e) = t(e) + Phi[e] . w``. It is solved exactly, layer by layer: Dijkstra from a virtual
source joined to the states of the previous layer by edges costing their distance labels
(plus one constant, which changes no argmin), so the heading and speed at each via-point are
chosen for the whole path, not greedily per segment.

:func:`join_drawn` is the other way of correcting: a drawn sub-path replaces the part of the
shown path between where it leaves and where it rejoins it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from shared.errors import InvalidInput, PlanningError
from shared.planning.dijkstra import InProcessPlanner
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def _via_states(planner: InProcessPlanner, xy: tuple[float, float], k: int, field: str = "via") -> IntArray:
    """The states at the lattice position nearest ``xy``, the ``k``-th point of ``field``."""
    g = planner.graph
    if g.kind == "abstract":
        v = int(xy[0])
        if v != xy[0] or not 0 <= v < g.n_states:
            raise InvalidInput(f"{field}[{k}]", "a vertex of the graph", xy)
        return np.array([v], dtype=np.int64)
    pos = g.nearest_position(*xy)
    if pos < 0:
        raise InvalidInput(f"{field}[{k}]", "a point on free floor of the map", xy)
    return g.states_at_position(pos)


def _cheapest_edges(planner: InProcessPlanner, costs: FloatArray) -> tuple[sp.csr_matrix, IntArray, IntArray]:
    """The graph with one edge per (u, v) (the cheapest of parallel ones), and that edge's id per pair."""
    g = planner.graph
    key = g.edge_src.astype(np.int64) * g.n_states + g.edge_dst
    order = np.lexsort((costs, key))
    first = np.ones(order.size, dtype=bool)
    first[1:] = key[order][1:] != key[order][:-1]
    pick = order[first]
    n = g.n_states
    m = sp.csr_matrix((costs[pick], (g.edge_src[pick], g.edge_dst[pick])), shape=(n + 1, n + 1))
    return m, np.asarray(key[pick], dtype=np.int64), pick.astype(np.int64)


def through(
    planner: InProcessPlanner, layers: Sequence[IntArray], w: FloatArray, task_id: str = "correction"
) -> IntArray:
    """Edges of the cheapest path from any state of ``layers[0]`` through one state of each layer in
    order to any state of the last, under weights ``w`` (the layered search of the module docstring)."""
    g = planner.graph
    base, keys, edge_of = _cheapest_edges(planner, planner.edge_costs(w))
    n = g.n_states
    dist = np.full(n, np.inf)
    dist[layers[0]] = 0.0
    preds: list[npt.NDArray[np.int32]] = []
    for layer in layers[1:]:
        src = np.nonzero(np.isfinite(dist))[0]
        if src.size == 0:
            break
        offset = 1.0 - float(dist[src].min())
        extra = sp.csr_matrix((dist[src] + offset, (np.full(src.size, n), src)), shape=(n + 1, n + 1))
        d2, pred2 = dijkstra(sp.csr_matrix(base + extra), indices=np.array([n]), return_predecessors=True)
        d = np.asarray(d2, dtype=np.float64).ravel()
        preds.append(np.asarray(pred2, dtype=np.int32).ravel())
        dist = np.full(n, np.inf)
        dist[layer] = d[layer] - offset
    if not np.isfinite(dist).any() or len(preds) < len(layers) - 1:
        raise PlanningError(
            f"task {task_id}: no path from the start through every via-point to the goal", task_id=task_id
        )
    state = int(np.argmin(dist))
    chain: list[int] = []
    for pred in reversed(preds):  # backtrack each layer to the state where it left the virtual source
        while int(pred[state]) != n:
            u = int(pred[state])
            chain.append(int(edge_of[np.searchsorted(keys, u * n + state)]))
            state = u
    return np.array(chain[::-1], dtype=np.int64)


def snap(planner: InProcessPlanner, task: Task, via: Sequence[tuple[float, float]], w: npt.ArrayLike) -> PlanResult:
    """The cheapest path of ``task`` under weights ``w`` through ``via`` in order (see the module)."""
    wv = np.asarray(w, dtype=np.float64)
    layers = [planner.resolve_start(task), *[_via_states(planner, p, k) for k, p in enumerate(via)]]
    layers.append(planner.resolve_goal(task))
    edges = through(planner, layers, wv, task.task_id)
    return planner.path_result(task.task_id, edges, wv, start=int(layers[0][0]))


def join_drawn(
    planner: InProcessPlanner, shown: PlanResult, drawn: Sequence[tuple[float, float]], w: npt.ArrayLike
) -> PlanResult:
    """A drawn sub-path joined to the rest of the shown path.

    ``P`` is kept up to its state nearest the first drawn point and from its state nearest the last
    one (after the first), and between them replaced by the cheapest path under ``w`` through the
    drawn points (all of them as via-points), so the correction leaves and rejoins ``P`` in a
    state ``P`` itself passes, with its heading and speed.
    """
    if len(drawn) < 2:
        raise InvalidInput("drawn", "a sub-path of at least two points")
    if shown.poses.shape[0] != shown.states.shape[0]:
        raise InvalidInput("shown", "a lattice path with poses")
    wv = np.asarray(w, dtype=np.float64)
    xy = shown.poses[:, :2]
    leave = int(np.argmin(np.hypot(*(xy - np.asarray(drawn[0])).T)))
    rejoin = leave + int(np.argmin(np.hypot(*(xy[leave:] - np.asarray(drawn[-1])).T)))
    layers = [shown.states[leave : leave + 1], *[_via_states(planner, p, k, "drawn") for k, p in enumerate(drawn)]]
    layers.append(shown.states[rejoin : rejoin + 1])
    middle = through(planner, layers, wv, shown.task_id)
    edges = np.concatenate([shown.edges[:leave], middle, shown.edges[rejoin:]]).astype(np.int64)
    return planner.path_result(shown.task_id, edges, wv, start=int(shown.states[0]))
