"""Evaluation metrics of the thesis and of its peers, each computed in one checked place.

* path error (eqs. 4.8, 7.4) and regret (eq. 7.7) in one of three forms (:data:`ERROR_FORMS`,
  :func:`relative_error`; :func:`path_error` for two lattice paths);
* weight error (eq. 7.3) ``(1 - m) / 2`` with the alignment ``m = cos(w, w_user)`` of Sadigh et
  al. 2017 and Biyik et al. 2019 (:func:`alignment`);
* relative reward of the peers (:func:`relative_reward`);
* task and global time ratio (5.2.4): mean duration of the optimal paths under the
  specification over the mean duration of the fastest paths without it;
* entropy ratio (eqs. 5.4-5.6): ``H_G / H_G'`` with ``H(v) = -sum_j p(v, j) log2 p(v, j)``
  and ``p(v, j)`` proportional to ``1 / c_min(v, j)``.

Costs are minimized; a reward ``R`` enters as the cost ``c = -R``. A metric refuses what it
cannot compute (an optimum that is not one, a ratio of costs of the wrong sign) with an
``InvalidInput`` naming the candidate and the weight, never a silent wrong number.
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
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]


ERROR_FORMS = ("ratio", "reward-ratio", "difference")


def relative_error(
    cost: FloatArray | float,
    best: FloatArray | float,
    form: str = "ratio",
    *,
    candidate: object = None,
    weight: object = None,
) -> FloatArray:
    """Error of a path P under a weight w from ``c = c(P, w)`` and the optimum ``c* = c*(w)``, elementwise.

    ``form`` (each is >= 0, and 0 exactly at the optimum):

    * ``ratio``: ``c / c* - 1`` (eqs. 4.8, 7.4; the regret of eq. 7.7 is this plus 1), for costs;
      needs ``c* > 0``;
    * ``reward-ratio``: ``1 - R / R*`` with ``R = -c`` (thesis 7.4, Driver: its form for rewards);
      needs ``R* > 0``, i.e. ``c* < 0``;
    * ``difference``: ``c - c* = R* - R``, the cost gap (costs and rewards of any sign).

    Refused with ``InvalidInput`` when ``c < c*`` beyond 1e-9 relative (``c*`` is then no
    optimum) or when the form's sign condition fails. ``candidate`` and ``weight`` label the
    entries in that message: an array broadcast like ``cost`` (one label per entry) or one label
    for all; by default the entry's index.
    """
    if form not in ERROR_FORMS:
        raise InvalidInput("form", "one of " + ", ".join(ERROR_FORMS), form)
    c, b = np.broadcast_arrays(np.asarray(cost, dtype=np.float64), np.asarray(best, dtype=np.float64))

    def refuse(bad: npt.NDArray[np.bool_], why: str) -> None:
        k = tuple(int(i) for i in np.unravel_index(int(np.argmax(bad)), bad.shape))
        raise InvalidInput(
            "features",
            f"candidate {_label(candidate, k, c.shape)} under weight {_label(weight, k, c.shape)}: {why}",
            {"cost": float(c[k]), "optimal cost": float(b[k])},
        )

    if (bad := c < b - 1e-9 * np.maximum(np.abs(b), 1.0)).any():
        refuse(bad, "a cost no lower than the optimal cost c*(w) (the optimum over a set holding the candidate)")
    if form == "ratio":
        if (bad := b <= 0).any():
            refuse(bad, "a positive optimal cost c*(w) for the ratio form of eq. 7.4 (else: the difference form)")
        return np.asarray(np.maximum(c / b - 1.0, 0.0), dtype=np.float64)
    if form == "reward-ratio":
        if (bad := b >= 0).any():
            refuse(bad, "a positive optimal reward R*(w) for the reward form 1 - R / R* (else: the difference form)")
        return np.asarray(np.maximum(1.0 - c / b, 0.0), dtype=np.float64)
    return np.asarray(np.maximum(c - b, 0.0), dtype=np.float64)


def _label(label: object, k: tuple[int, ...], shape: tuple[int, ...]) -> object:
    """The label of entry ``k``: its index by default, ``label[k]`` for an array, else ``label`` itself."""
    if label is None:
        return k[0] if len(k) == 1 else k or 0
    if isinstance(label, np.ndarray):
        return np.broadcast_to(label, shape)[k].item()
    return label


def path_cost(phi: FloatArray, travel_time: float, w: FloatArray) -> float:
    """``c(P, w) = phi(P) . w + t(P)`` in seconds (thesis eq. 4.3)."""
    return float(travel_time + np.dot(phi, w))


def path_error(path: PlanResult, optimal: PlanResult, w_user: FloatArray) -> float:
    """``Err_Path = c(P, w_user) / c(P_user, w_user) - 1`` (thesis eqs. 4.8, 7.4); 0 when P is optimal."""
    best = path_cost(optimal.phi, optimal.travel_time, w_user)
    cost = path_cost(path.phi, path.travel_time, w_user)
    return float(relative_error(cost, best, "ratio", candidate="P", weight="w_user"))


def alignment(w: FloatArray, w_user: FloatArray) -> float:
    """``m = w . w_user / (|w| |w_user|)`` in [-1, 1], the cosine of the angle between two weights.

    The weight metric of Sadigh et al. 2017 and Biyik et al. 2019 (1: the same direction).
    """
    nw, nu = float(np.linalg.norm(w)), float(np.linalg.norm(w_user))
    if nw == 0.0 or nu == 0.0:
        raise InvalidInput("w", "non-zero weight vectors (the angle of a zero vector is undefined)")
    return float(np.clip(float(np.dot(w, w_user)) / (nw * nu), -1.0, 1.0))


def weight_error(w: FloatArray, w_user: FloatArray) -> float:
    """``Err_Weight = (1 - w . w_user / (|w| |w_user|)) / 2 = (1 - m) / 2`` in [0, 1] (thesis eq. 7.3)."""
    return 0.5 * (1.0 - alignment(w, w_user))


def relative_reward(features: FloatArray, chosen: int, w_user: FloatArray) -> float:
    """``(R(P) - R_min) / (R* - R_min)`` in [0, 1] for candidate ``chosen`` of a finite set (rows are costs).

    The peers' relative reward (reward-learning-scale-feedback, Wilde et al. 2021): ``R = -c =
    -F . w_user``, ``R*`` the best and ``R_min`` the worst reward of the set; 1 for the user's
    optimum, 0 for the worst candidate. Refused when every candidate earns the same under ``w_user``.
    """
    w = np.asarray(w_user, dtype=np.float64)
    costs = np.asarray(features, dtype=np.float64) @ w
    lo, hi = float(costs.min()), float(costs.max())
    if hi - lo <= 1e-12 * max(abs(hi), abs(lo), 1.0):
        raise InvalidInput("w_user", "a weight under which the candidates' rewards differ", np.round(w, 4).tolist())
    return float(np.clip((hi - costs[chosen]) / (hi - lo), 0.0, 1.0))


def task_time_ratio(planner: InProcessPlanner, tasks: Sequence[Task], w: FloatArray) -> float:
    """Mean optimal-path duration for ``w`` over the mean fastest duration (rules ignored)."""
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
