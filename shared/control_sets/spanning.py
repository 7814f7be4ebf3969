"""The t-error of a connection set on the neighbourhood lattice (thesis 3.1.2, eq. 3.1) and the greedy spanner.

The *neighbourhood graph* ``G^B`` has the ``2 S`` canonical starts and the box states ``V`` as
nodes; a connection ``b`` of start class ``(p, v)`` applied at a node with heading ``h`` and
speed ``v`` (``h mod 2 = p``) is an edge to the node it reaches, rotated by ``h // 2`` quarter
turns, if that node lies in ``V``. Its cost is ``c_b = c_b^*(w)`` (eq. 8.2). Paths therefore
stay inside the box: the t-error is the thesis' ``tau(E) = max_{s, j in V} c_j^E / c_j^B``
(eq. 3.1) over the finite state set ``V``, where ``c_j^E`` is the cheapest path from ``s`` to
``j`` that uses only connections of ``E``.

``c_j^B`` is the cheapest path in ``G^B``, which is the direct trajectory whenever that is no
costlier than a concatenation (the thesis' almost-metric assumption); computing it as a shortest
path keeps ``tau(B) = 1`` also where the assumption fails. States that ``G^B`` cannot reach from
``s`` are left out of the maximum.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from shared.control_sets.neighbourhood import N_HEADINGS, rotate_cells
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import InvalidInput
from shared.planning._dijkstra import search

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class NeighbourhoodGraph:
    """``G^B`` for one weight vector: nodes ``0 .. 2S-1`` are the starts, ``2S + j`` box state ``j``."""

    library: TrajectoryLibrary
    cost: FloatArray  # (B,) c_b^*(w), inf where no member is feasible
    member: IntArray  # (B,) optimal member per connection
    src: IntArray  # (E,) sorted
    dst: IntArray
    connection: IntArray  # (E,) connection id of each edge
    reference: FloatArray  # (2S, N) c^B_s(j): cheapest path cost from every start
    indptr: IntArray  # (N + 1,) out-edges of node n: indptr[n]:indptr[n + 1]
    rev_indptr: IntArray  # (N + 1,) in-edges of node n: rev_edge[rev_indptr[n]:rev_indptr[n + 1]]
    rev_edge: IntArray

    @property
    def n_starts(self) -> int:
        return self.library.neighbourhood.n_classes

    @property
    def n_nodes(self) -> int:
        return self.n_starts + self.library.neighbourhood.n_box_states

    def targets(self) -> tuple[IntArray, IntArray]:
        """(start, node) pairs of the t-error: box states reachable from the start in ``G^B``."""
        s, j = np.nonzero(np.isfinite(self.reference[:, self.n_starts :]))
        return s.astype(np.int64), (j + self.n_starts).astype(np.int64)

    def distances(self, chosen: npt.ArrayLike) -> FloatArray:
        """(2S, N) cheapest path costs from every start using only connections with ``chosen[b]``."""
        mask = np.asarray(chosen, dtype=np.bool_)[self.connection]
        return _shortest(self.n_nodes, self.src[mask], self.dst[mask], self.cost[self.connection[mask]], self.n_starts)

    def distances_from(self, s: int, chosen: npt.ArrayLike) -> FloatArray:
        """(N,) cheapest path costs from start ``s`` using only connections with ``chosen[b]``."""
        mask = np.asarray(chosen, dtype=np.bool_)[self.connection]
        m = sp.csr_matrix(
            (self.cost[self.connection[mask]], (self.src[mask], self.dst[mask])), shape=(self.n_nodes,) * 2
        )
        d = np.asarray(dijkstra(m, directed=True, indices=np.array([s])), dtype=np.float64)
        return np.asarray(d[0], dtype=np.float64)

    def t_error(self, chosen: npt.ArrayLike) -> float:
        """``tau(E) = max_{s, j} c_j^E / c_j^B`` (eq. 3.1); ``inf`` when ``E`` misses a reachable state."""
        d = self.distances(chosen)
        s, j = self.targets()
        return float(np.max(d[s, j] / self.reference[s, j]))


def _shortest(n: int, src: IntArray, dst: IntArray, cost: FloatArray, n_starts: int) -> FloatArray:
    m = sp.csr_matrix((cost, (src, dst)), shape=(n, n))
    return np.asarray(dijkstra(m, directed=True, indices=np.arange(n_starts)), dtype=np.float64)


def neighbourhood_graph(library: TrajectoryLibrary, w: npt.ArrayLike) -> NeighbourhoodGraph:
    """Build ``G^B`` (module docstring) for weights ``w`` and the reference costs ``c^B_s(j)``."""
    nb = library.neighbourhood
    conns = library.connections
    member, cost = library.optimal_members(w)
    n_s, n_c = nb.n_speeds, nb.n_classes
    pos = nb.positions
    srcs, dsts, cids = [], [], []
    for c in range(n_c):
        p, v = divmod(c, n_s)
        b = np.nonzero((conns.cls == c) & np.isfinite(cost))[0]
        # nodes of class c: the start itself (rotation 0) and box states with h % 2 = p and speed v
        headings = np.arange(p, N_HEADINGS, 2)
        bp, bh = np.meshgrid(np.arange(pos.shape[0]), headings, indexing="ij")
        node_pos = np.concatenate([np.zeros((1, 2), np.int64), pos[bp.ravel()]])
        node_h = np.concatenate([[p], bh.ravel()])
        node_id = np.concatenate([[c], n_c + nb.box_state(bp.ravel(), bh.ravel(), v)])
        r = node_h // 2
        tx, ty = rotate_cells(conns.dx[b][None, :], conns.dy[b][None, :], r[:, None])
        tpos = nb.box_position(node_pos[:, 0, None] + tx, node_pos[:, 1, None] + ty)
        th = (conns.end_heading[b][None, :] + 2 * r[:, None]) % N_HEADINGS
        inside = tpos >= 0
        ni, bi = np.nonzero(inside)
        srcs.append(node_id[ni])
        dsts.append(n_c + nb.box_state(tpos[ni, bi], th[ni, bi], conns.end_speed[b][bi]))
        cids.append(b[bi])
    src, dst, cid = (np.concatenate(a).astype(np.int64) for a in (srcs, dsts, cids))
    order = np.argsort(src, kind="stable")
    src, dst, cid = src[order], dst[order], cid[order]
    n = n_c + nb.n_box_states
    reference = _shortest(n, src, dst, cost[cid], n_c)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n))]).astype(np.int64)
    rev_edge = np.argsort(dst, kind="stable").astype(np.int64)
    rev_indptr = np.concatenate([[0], np.cumsum(np.bincount(dst, minlength=n))]).astype(np.int64)
    return NeighbourhoodGraph(library, cost, member, src, dst, cid, reference, indptr, rev_indptr, rev_edge)


class _PairCheck:
    """Cheapest ``E``-path cost of one (start, node) pair by the compiled bidirectional search, on
    the edges of the chosen connections (a compact CSR, rebuilt after each addition)."""

    def __init__(self, graph: NeighbourhoodGraph) -> None:
        self.graph = graph
        by_conn = np.argsort(graph.connection, kind="stable")
        bounds = np.searchsorted(graph.connection[by_conn], np.arange(graph.cost.shape[0] + 1))
        self._by_conn, self._bounds = by_conn, bounds
        self._selected = np.zeros(0, dtype=np.int64)
        self._pf = np.empty(graph.n_nodes, dtype=np.int64)
        self._pb = np.empty(graph.n_nodes, dtype=np.int64)
        self._dirty = True

    def add(self, b: int) -> None:
        new = self._by_conn[self._bounds[b] : self._bounds[b + 1]]
        self._selected = np.sort(np.concatenate([self._selected, new]))
        self._dirty = True

    def _rebuild(self) -> None:
        g, e = self.graph, self._selected
        nodes = np.arange(g.n_nodes + 1)
        self._src = g.src[e]
        self._dst = g.dst[e]
        self._cost = g.cost[g.connection[e]]
        self._indptr = np.searchsorted(self._src, nodes).astype(np.int64)
        key = self._dst.astype(np.int16 if g.n_nodes < 2**15 else np.int64)  # int16: numpy's radix sort
        self._rev = np.argsort(key, kind="stable").astype(np.int64)
        self._rev_indptr = np.searchsorted(self._dst[self._rev], nodes).astype(np.int64)
        self._dst32, self._src32 = self._dst.astype(np.int32), self._src.astype(np.int32)
        self._dirty = False

    def within(self, s: int, j: int, limit: float) -> bool:
        """Whether the cheapest path from ``s`` to ``j`` over chosen connections costs at most ``limit``."""
        if self._dirty:
            self._rebuild()
        meet = search(
            self._indptr,
            self._dst32,
            self._rev_indptr,
            self._rev,
            self._src32,
            self._cost,
            np.array([s], dtype=np.int64),
            np.array([j], dtype=np.int64),
            self._pf,
            self._pb,
            float(limit),
        )
        if meet < 0:
            return False
        total, v = 0.0, int(meet)
        while self._pf[v] >= 0:
            total += self._cost[self._pf[v]]
            v = int(self._src[self._pf[v]])
        v = int(meet)
        while self._pb[v] >= 0:
            total += self._cost[self._pb[v]]
            v = int(self._dst[self._pb[v]])
        return total <= limit


@dataclass(frozen=True)
class GreedyResult:
    """A connection set from :func:`greedy_spanner` and its t-error."""

    chosen: npt.NDArray[np.bool_]
    t_error: float
    threshold: float


def _greedy_at(graph: NeighbourhoodGraph, t: float, budget: int) -> npt.NDArray[np.bool_] | None:
    """Greedy t-spanner: visit (s, j) by increasing ``c^B_s(j)``; if ``c^E_s(j) > t c^B_s(j)``, add the
    connection of an edge ``i -> j`` with ``c^E_s(i) + c_e <= t c^B_s(j)``: the direct connection
    ``(s, j)`` if it qualifies and its class has budget left, else the cheapest qualifying edge,
    from a class with budget left if there is one. One always qualifies: the last edge of the cheapest
    ``G^B`` path, whose predecessor was visited before and is t-spanned. ``None`` when a class
    would exceed ``budget``."""
    s_all, j_all = graph.targets()
    ref = graph.reference[s_all, j_all]
    order = np.argsort(ref, kind="stable")
    chosen = np.zeros(graph.cost.shape[0], dtype=np.bool_)
    classes = graph.library.connections.cls
    used = np.zeros(graph.n_starts, dtype=np.int64)
    check = _PairCheck(graph)
    n_box = graph.library.neighbourhood.n_box_states
    for k in order:
        s, j = int(s_all[k]), int(j_all[k])
        limit = t * ref[k] * (1 + 1e-12) if np.isfinite(t) else np.inf
        if check.within(s, j, limit):
            continue
        b = s * n_box + (j - graph.n_starts)
        if not np.isfinite(t):
            b = _widest(graph, chosen, used, budget=budget, s=s, j=j)
        elif not (np.isfinite(graph.cost[b]) and graph.cost[b] <= limit and used[s] < budget):
            b = _qualifying(graph, chosen, used, budget=budget, s=s, j=j, limit=limit)
        chosen[b] = True
        check.add(b)
        used[classes[b]] += 1
        if used[classes[b]] > budget:
            return None
    return chosen


def _widest(
    graph: NeighbourhoodGraph, chosen: npt.NDArray[np.bool_], used: IntArray, *, budget: int, s: int, j: int
) -> int:
    """For reaching alone (``t = inf``): of the connections of edges into ``j`` from a node already
    reached from ``s``, the one whose edges newly reach the most (start, node) pairs in one step
    (from a class with budget left if there is one)."""
    mask = chosen[graph.connection]
    m = sp.csr_matrix((np.ones(int(mask.sum())), (graph.src[mask], graph.dst[mask])), shape=(graph.n_nodes,) * 2)
    reached = np.isfinite(dijkstra(m, directed=True, indices=np.arange(graph.n_starts), unweighted=True))
    into = np.nonzero((graph.dst == j) & reached[s, graph.src])[0]
    cand = np.unique(graph.connection[into])
    pos = np.searchsorted(cand, graph.connection)
    mine = (pos < cand.size) & (cand[np.minimum(pos, cand.size - 1)] == graph.connection)
    e = np.nonzero(mine)[0]
    gain = np.zeros(cand.size)
    for start in range(graph.n_starts):
        new = reached[start, graph.src[e]] & ~reached[start, graph.dst[e]]
        gain += np.bincount(pos[e][new], minlength=cand.size)
    full = used[graph.library.connections.cls[cand]] >= budget
    return int(cand[np.lexsort((graph.cost[cand], -gain, full))[0]])


def _qualifying(
    graph: NeighbourhoodGraph,
    chosen: npt.NDArray[np.bool_],
    used: IntArray,
    *,
    budget: int,
    s: int,
    j: int,
    limit: float,
) -> int:
    """The connection to add for ``(s, j)`` when the direct one does not do (see :func:`_greedy_at`)."""
    d = graph.distances_from(s, chosen)
    into = np.nonzero(graph.dst == j)[0]
    total = d[graph.src[into]] + graph.cost[graph.connection[into]]
    ok = into[total <= limit]
    if ok.size == 0:  # cannot happen for a visit in order; keep the cheapest G^B edge
        ok = into[np.argmin(graph.reference[s, graph.src[into]] + graph.cost[graph.connection[into]])][None]
    full = used[graph.library.connections.cls[graph.connection[ok]]] >= budget
    cost = d[graph.src[ok]] + graph.cost[graph.connection[ok]]
    return int(graph.connection[ok[np.lexsort((cost, full))[0]]])


def smallest_threshold(
    fits: Callable[[float], npt.NDArray[np.bool_] | None], *, upper: float | None, tol: float
) -> tuple[npt.NDArray[np.bool_] | None, float]:
    """The set ``fits(t)`` builds at the smallest threshold ``t >= 1`` where it builds one (None: not
    there), found by bisection to a relative ``tol``: from ``upper`` if it is finite, else after
    doubling ``t`` from 2 until it fits (up to 1e6). ``(None, inf)`` when no threshold tried fits."""
    if upper is not None and np.isfinite(upper):
        lo, hi = 1.0, float(upper)
        c = fits(hi)
    else:
        lo, hi = 1.0, 2.0
        while (c := fits(hi)) is None and hi < 1e6:
            lo, hi = hi, 2 * hi
    if c is None:
        return None, np.inf
    best, best_t = c, hi
    while hi - lo > tol * lo:
        mid = 0.5 * (lo + hi)
        c = fits(mid)
        if c is None:
            lo = mid
        else:
            hi, best, best_t = mid, c, mid
    return best, best_t


def greedy_spanner(
    graph: NeighbourhoodGraph, k: int, *, upper: float | None = None, tol: float = 0.005
) -> GreedyResult:
    """The smallest threshold ``t`` (bisection to a relative ``tol``) whose greedy t-spanner has at most
    ``k`` connections per start class, then the remaining budget spent by :func:`fill_budget`.

    The classic greedy spanner (Althoefer et al., 1993) applied to control sets; it is the
    fallback of, and the upper bound handed to, the MILP of :mod:`shared.control_sets.mkscs`.
    ``upper`` is a threshold known to fit (the result's ``threshold`` for a smaller ``k``: a larger
    budget only ever fails later), which shortens the search.
    """
    if k < 1:
        raise InvalidInput("k", "a budget of at least one connection", k)
    reach = _greedy_at(graph, np.inf, k)
    if reach is None:
        raise InvalidInput("k", f"a budget per start that reaches every state of the box (more than {k})", k)
    found, best_t = smallest_threshold(lambda t: _greedy_at(graph, t, k), upper=upper, tol=tol)
    best = reach if found is None else found
    best = fill_budget(graph, best, k)
    return GreedyResult(best, graph.t_error(best), best_t)


def fill_budget(graph: NeighbourhoodGraph, chosen: npt.NDArray[np.bool_], k: int) -> npt.NDArray[np.bool_]:
    """Spend what is left of each class's budget on the worst pairs: for the pair of largest ratio
    ``c^E_s(j) / c^B_s(j)`` that some edge ``i -> j`` of a class with budget left would shorten,
    add the connection of the edge minimising ``c^E_s(i) + c_e``; repeat."""
    out = chosen.copy()
    classes = graph.library.connections.cls
    s_all, j_all = graph.targets()
    ref = graph.reference[s_all, j_all]
    into_ptr = graph.rev_indptr
    while True:
        room = k - np.bincount(classes[out], minlength=graph.n_starts)
        if not (room > 0).any():
            return out
        d = graph.distances(out)
        ratio = d[s_all, j_all] / ref
        added = False
        for w in np.argsort(-ratio, kind="stable"):
            if ratio[w] <= 1 + 1e-12:
                return out
            s, j = int(s_all[w]), int(j_all[w])
            into = graph.rev_edge[into_ptr[j] : into_ptr[j + 1]]
            conn = graph.connection[into]
            val = d[s, graph.src[into]] + graph.cost[conn]
            ok = (val < d[s, j] * (1 - 1e-12)) & (room[classes[conn]] > 0) & ~out[conn]
            if ok.any():
                out[conn[ok][np.argmin(val[ok])]] = True
                added = True
                break
        if not added:
            return out
