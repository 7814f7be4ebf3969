"""A second heuristic for the MKSCS (thesis Problem 7, eq. 8.14): the set-cover spanner.

The greedy spanner of :mod:`shared.control_sets.spanning` visits the (start, state) pairs in
order of their reference cost and adds, for each pair it cannot reach within ``t c^B_s(j)``, the
direct connection when its class has budget left. It spends a class's budget on the first pairs
it meets, so at small ``k`` it fits no finite ``t`` at all for some weights (the sets are then
"reach every state" sets, whose t-error is large). The set-cover spanner asks, for a threshold
``t``, which connection fixes the most pairs still above the threshold:

    V_t(E) = {(s, j) : c^E_s(j) > t c^B_s(j)}
    gain(b) = |{(s, j) in V_t(E) : some edge i -> j of b has c^E_s(i) + c_b <= t c^B_s(j)}|

Each round it adds, for every start class with budget left, the connection of that class with
the largest gain (the cheaper one on a tie), recomputes ``c^E`` (Dijkstra from the ``2S`` starts)
and repeats until ``V_t`` is empty (the set is a t-spanner: ``tau(E) <= t``, eq. 3.1) or no
connection with budget left has a positive gain (``t`` does not fit ``k``). A round always has a
candidate while budgets last: the pair of ``V_t`` with the least ``c^B_s(j)`` is fixed by the last
edge ``i -> j`` of its cheapest ``G^B`` path, since ``(s, i)``, cheaper, is not in ``V_t``:
``c^E_s(i) + c_e <= t c^B_s(i) + c_e <= t (c^B_s(i) + c_e) = t c^B_s(j)``.

The threshold is bisected as for the greedy spanner; the budget left is spent by the same fill.
Neither heuristic dominates (at ``k = 100`` per start the greedy is sometimes lower); the MKSCS
takes the lower t-error of the two as its fallback and as the MILP's upper bound.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.control_sets.spanning import GreedyResult, NeighbourhoodGraph, fill_budget, smallest_threshold
from shared.errors import InvalidInput

BoolArray = npt.NDArray[np.bool_]


def _cover_at(graph: NeighbourhoodGraph, t: float, budget: int) -> BoolArray | None:
    """A t-spanner of at most ``budget`` connections per class by the rounds of the module
    docstring, or None when ``t`` does not fit."""
    s_all, j_all = graph.targets()
    classes = graph.library.connections.cls
    edge_class = classes[graph.connection]
    c_e = graph.cost[graph.connection]
    limit = np.full(graph.reference.shape, np.inf)
    limit[s_all, j_all] = t * graph.reference[s_all, j_all] * (1 + 1e-12)
    chosen = np.zeros(graph.cost.shape[0], dtype=np.bool_)
    used = np.zeros(graph.n_starts, dtype=np.int64)
    n_conn = graph.cost.shape[0]
    members = [np.nonzero((classes == c) & np.isfinite(graph.cost))[0] for c in range(graph.n_starts)]
    finite = graph.cost[np.isfinite(graph.cost)]
    tie = np.where(np.isfinite(graph.cost), graph.cost, 0.0) / (2.0 * float(finite.max()))  # < 1/2: cheaper wins a tie
    while True:
        d = graph.distances(chosen)
        violated = d > limit
        if not violated.any():
            return chosen
        hot = np.asarray(violated.any(axis=0), dtype=np.bool_)[graph.dst]
        e = np.nonzero(hot & ~chosen[graph.connection] & (used[edge_class] < budget))[0]
        if e.size == 0:
            return None
        dst = graph.dst[e]
        fixes = violated[:, dst] & (d[:, graph.src[e]] + c_e[e] <= limit[:, dst])
        gain = np.bincount(graph.connection[e], weights=fixes.sum(axis=0), minlength=n_conn)
        key = gain - tie
        added = False
        for c in np.nonzero(used < budget)[0]:
            b = int(members[c][np.argmax(key[members[c]])])
            if gain[b] > 0:
                chosen[b] = True
                used[c] += 1
                added = True
        if not added:
            return None


def cover_spanner(
    graph: NeighbourhoodGraph, k: int, *, upper: float | None = None, tol: float = 0.005
) -> GreedyResult | None:
    """The smallest threshold ``t`` (bisection to a relative ``tol``) whose set-cover spanner has at
    most ``k`` connections per start class, the rest of the budget spent on the worst pairs; None
    when no threshold up to ``upper`` (or ``1e6``) fits.

    ``upper``: a threshold to start from (the greedy spanner's t-error); the search stops at once
    if the cover cannot do better than it.
    """
    if k < 1:
        raise InvalidInput("k", "a budget of at least one connection", k)
    best, best_t = smallest_threshold(lambda t: _cover_at(graph, t, k), upper=upper, tol=tol)
    if best is None:
        return None
    best = fill_budget(graph, best, k)
    return GreedyResult(best, graph.t_error(best), best_t)
