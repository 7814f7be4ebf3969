"""Metrics of a specification on a motion graph (thesis 5.2.4); learning errors are in
:mod:`shared.planning.accuracy`.

* task and global time ratio (5.2.4): mean duration of the optimal paths under the
  specification over the mean duration of the fastest paths without it;
* entropy ratio (eqs. 5.4-5.6): ``H_G / H_G'`` with ``H(v) = -sum_j p(v, j) log2 p(v, j)``
  and ``p(v, j)`` proportional to ``1 / c_min(v, j)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from shared.errors import InvalidInput
from shared.lattice.graph import MotionGraph
from shared.planning.dijkstra import InProcessPlanner
from shared.planning.task import Task

FloatArray = npt.NDArray[np.float64]


def task_time_ratio(planner: InProcessPlanner, tasks: Sequence[Task], w: FloatArray) -> float:
    """The task time ratio of thesis 5.2.4: ``mean_k t(P_k^w) / mean_k t(P_k^0)``, dimensionless.

    ``P_k^w`` is task k's optimal path under the specification weighted by ``w`` (eq. 5.1),
    ``P_k^0`` its fastest path with every rule ignored (``w = 0``); durations in seconds. 1 means
    the rules cost no time; 1.2 means they make the paths 20 % longer on average.

    Parameters
    ----------
    planner : InProcessPlanner
        The motion graph and feature matrix of the specification.
    tasks : sequence of Task
        The start-goal pairs ``V'`` (at least one).
    w : array (D,)
        The constraint weights, seconds per unit of violation.

    Returns
    -------
    float
        The ratio of the mean durations.
    """
    if not tasks:
        raise InvalidInput("tasks", "at least one task")
    both = planner.plan_batch(tasks, np.vstack([w, np.zeros(planner.dim)]))
    return float(np.mean([r.travel_time for r in both[0]]) / np.mean([r.travel_time for r in both[1]]))


def _tree_times(dist: FloatArray, pred: npt.NDArray[np.int32], step_time: FloatArray) -> FloatArray:
    """Durations along a shortest-path tree: ``T[v] = T[pred[v]] + t(pred[v], v)`` by pointer doubling."""
    total = np.where(pred >= 0, step_time, 0.0)
    hop = pred.astype(np.int64)
    while (hop >= 0).any():
        has = hop >= 0
        total = total + np.where(has, total[np.maximum(hop, 0)], 0.0)
        hop = np.where(has, hop[np.maximum(hop, 0)], -1)
    return np.where(np.isfinite(dist), total, np.nan)


def _mean_durations(
    planner: InProcessPlanner, costs: FloatArray, sources: npt.NDArray[np.int64], targets: npt.NDArray[np.int64]
) -> FloatArray:
    g = planner.graph
    m = sp.csr_matrix((costs, g.edge_dst, g.indptr), shape=(g.n_states, g.n_states))
    dist, pred = dijkstra(m, indices=sources, return_predecessors=True)
    out = np.empty(sources.size)
    cheapest = _cheapest_edge_lookup(g, costs)
    for k in range(sources.size):
        p = pred[k]
        step = np.zeros(g.n_states)
        has = p >= 0
        # duration of the cheapest edge pred -> v (the one Dijkstra relaxed)
        pv = np.nonzero(has)[0]
        step[pv] = cheapest(p[pv].astype(np.int64), pv)
        times = _tree_times(dist[k], p, step)[targets]
        times = times[np.isfinite(times) & (targets != sources[k])]
        out[k] = times.mean() if times.size else np.nan
    return out


def _cheapest_edge_lookup(
    g: MotionGraph, costs: FloatArray
) -> Callable[[npt.NDArray[np.int64], npt.NDArray[np.int64]], FloatArray]:
    """Duration of the cheapest edge u -> v for many pairs; the edges are sorted once per cost vector."""
    key = g.edge_src.astype(np.int64) * g.n_states + g.edge_dst
    order = np.lexsort((costs, key))
    skey = key[order]

    def lookup(u: npt.NDArray[np.int64], v: npt.NDArray[np.int64]) -> FloatArray:
        first = np.searchsorted(skey, u * g.n_states + v)
        return np.asarray(g.edge_duration[order[first]], dtype=np.float64)

    return lookup


def global_time_ratio(
    planner: InProcessPlanner, w: FloatArray, *, rng: np.random.Generator, sources: int = 32
) -> float:
    """Global time ratio (5.2.4) over position pairs, from ``sources`` random start positions.

    The thesis takes all pairs ``V x V``; on a lattice that is |V| Dijkstra runs, so the mean is
    estimated from a seeded sample of start positions to every reachable position (exact when
    ``sources`` >= the number of positions). Start states stand still (speed 0).
    """
    g = planner.graph
    n_pos = g.n_states // g.states_per_position
    picks = rng.choice(n_pos, size=min(sources, n_pos), replace=False)
    src = picks * g.states_per_position  # heading 0, speed 0
    targets = np.arange(0, g.n_states, g.states_per_position, dtype=np.int64)  # one state per position
    w_costs = planner.edge_costs(w)
    free_costs = planner.edge_costs(np.zeros(planner.dim))
    spec = _mean_durations(planner, w_costs, src.astype(np.int64), targets)
    free = _mean_durations(planner, free_costs, src.astype(np.int64), targets)
    ok = np.isfinite(spec) & np.isfinite(free)
    return float(spec[ok].mean() / free[ok].mean())


def graph_entropy(g: MotionGraph, costs: FloatArray) -> float:
    """``H_G = sum_v H(v)``, ``H(v) = -sum_{j in N(v)} p log2 p``, ``p ~ 1 / c_min(v, j)`` (eqs. 5.4-5.6)."""
    key = g.edge_src.astype(np.int64) * g.n_states + g.edge_dst
    uniq, inv = np.unique(key, return_inverse=True)
    cmin = np.full(uniq.size, np.inf)
    np.minimum.at(cmin, inv, costs)
    src = uniq // g.n_states
    inv_c = np.where(np.isfinite(cmin), 1.0 / cmin, 0.0)
    denom = np.bincount(src, weights=inv_c, minlength=g.n_states)
    p = np.divide(inv_c, denom[src], out=np.zeros_like(inv_c), where=denom[src] > 0)
    terms = np.where(p > 0, -p * np.log2(np.where(p > 0, p, 1.0)), 0.0)
    return float(terms.sum())


def entropy_ratio(planner: InProcessPlanner, w: FloatArray) -> float:
    """``eta = H_G / H_G'``: the specification's graph (costs ``t + Phi w``) over the rule-free one."""
    g = planner.graph
    return graph_entropy(g, planner.edge_costs(w)) / graph_entropy(g, g.edge_duration)
