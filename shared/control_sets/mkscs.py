"""The minimal k-spanning connection set (MKSCS, thesis Problem 7, eq. 8.14) by mixed-integer programming.

Thesis 8.2.5 takes the MTSCSP program of Botros and Smith, bounds the set size by ``k`` and
minimises the t-error instead of the size. Ours, on the neighbourhood graph ``G^B`` of
:mod:`shared.control_sets.spanning` (starts ``s``, box states ``j``, edges ``e = (i -> j)``
carrying connection ``b(e)`` at cost ``c_e``, reference costs ``c_s(j) = c^B_s(j)``)::

    min  tau
    s.t. sum_{b in class p} x_b <= k                          for every start class p
         y_se <= x_b(e)                                       an edge is usable if its connection is chosen
         sum_{e into j} y_se = 1                              every j picks the last edge of its path from s
         d_sj >= d_si + c_e - M_se (1 - y_se)                 (d_ss = 0) the path cost along the picks
         c_s(j) <= d_sj <= tau c_s(j)                         eq. 3.1
         x, y binary

The picks form a tree from ``s`` (costs are positive, so ``d`` grows along a pick and no cycle
is feasible); ``d_sj`` is the cost of its path, at least the cheapest path with ``E``, and the
cheapest paths form such a tree, so the optimum is ``tau`` of eq. 3.1 exactly. ``M_se =
t_up c_s(i) + c_e - c_s(j)`` with ``t_up`` the fallback heuristic's t-error, and only edges with
``c_s(i) + c_e <= t_up c_s(j)`` get a ``y`` (no other edge can lie on a path within ``t_up``),
so the fallback set stays feasible and ``tau <= t_up``.

Solved by HiGHS through :func:`scipy.optimize.milp` with a time limit; the result carries the
best incumbent, the dual bound and the relative gap. ``t_up`` and the fallback come from the
better of two heuristics, the greedy spanner (:mod:`shared.control_sets.spanning`) and the
set-cover spanner (:mod:`shared.control_sets.cover`). Without an incumbent better than the
fallback, the fallback is returned (``method = "greedy"`` or ``"cover"``) with the MILP's bound.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, milp

from shared.control_sets.cover import cover_spanner
from shared.control_sets.spanning import GreedyResult, NeighbourhoodGraph, greedy_spanner
from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class ControlSetSolution:
    """A connection set of at most ``k`` per start class and how it was found.

    ``t_error`` is eq. 3.1 recomputed by Dijkstra for ``chosen``; ``bound`` is the MILP's dual
    bound (a lower bound on the optimal t-error), ``gap = (t_error - bound) / t_error``.
    """

    chosen: BoolArray
    k: int
    t_error: float
    method: str  # "milp" (optimal or the incumbent at the time limit), "greedy", "cover", or "none" (nothing found)
    status: str  # "optimal", "time_limit" (the MILP stopped), "heuristic_only" (the MILP had no incumbent), "too_large"
    bound: float
    gap: float
    greedy_t_error: float
    seconds: float
    variables: int
    greedy_threshold: float = np.inf  # the greedy's t, a valid ``upper`` for a larger k
    cover_t_error: float = np.inf  # the set-cover spanner's (inf: it fitted no threshold below the greedy's t-error)

    @property
    def size(self) -> int:
        return int(self.chosen.sum())


@dataclass(frozen=True, eq=False)
class _Program:
    c: FloatArray
    integrality: IntArray
    bounds: Bounds
    constraints: LinearConstraint
    n_x: int
    usable: npt.NDArray[np.int64]


def _program(graph: NeighbourhoodGraph, k: int, t_up: float) -> _Program:
    """Assemble the MILP of the module docstring (sparse, one block of rows per constraint family)."""
    conns = graph.library.connections
    usable = np.nonzero(np.isfinite(graph.cost))[0]
    x_of = np.full(graph.cost.shape[0], -1, dtype=np.int64)
    x_of[usable] = np.arange(usable.size)
    n_x = usable.size
    s_all, j_all = graph.targets()
    n_pairs = s_all.size
    pair_of = np.full((graph.n_starts, graph.n_nodes), -1, dtype=np.int64)
    pair_of[s_all, j_all] = np.arange(n_pairs)
    ref = graph.reference
    c_e = graph.cost[graph.connection]
    # candidate (s, e): e = (i -> j), i = s or a box state reached from s, within t_up
    ys, ye = [], []
    for s in range(graph.n_starts):
        ri = ref[s, graph.src]
        ok = np.isfinite(ri) & (pair_of[s, graph.dst] >= 0)
        ok &= ri + c_e <= t_up * ref[s, graph.dst] * (1 + 1e-9) + 1e-12
        e = np.nonzero(ok)[0]
        ys.append(np.full(e.size, s))
        ye.append(e)
    y_s, y_e = np.concatenate(ys), np.concatenate(ye)
    n_y = y_s.size
    i_node, j_node = graph.src[y_e], graph.dst[y_e]
    from_start = i_node < graph.n_starts
    pj = pair_of[y_s, j_node]
    pi = np.where(from_start, -1, pair_of[y_s, np.where(from_start, 0, i_node)])
    ce = c_e[y_e]
    big_m = t_up * np.where(from_start, 0.0, ref[y_s, i_node]) + ce - ref[y_s, j_node]
    # variable layout: [x (n_x) | tau | d (n_pairs) | y (n_y)]
    o_tau, o_d, o_y = n_x, n_x + 1, n_x + 1 + n_pairs
    n_var = o_y + n_y
    rows: list[sp.coo_matrix] = []
    lo: list[FloatArray] = []
    hi: list[FloatArray] = []

    def block(r: IntArray, cols: IntArray, vals: FloatArray, lb: FloatArray, ub: FloatArray) -> None:
        """Rows ``lb <= A x <= ub`` with ``A[r, cols] = vals`` (one block of constraints)."""
        rows.append(sp.coo_matrix((vals, (r.astype(np.int64), cols.astype(np.int64))), shape=(lb.size, n_var)))
        lo.append(lb)
        hi.append(ub)

    n_c = graph.n_starts
    cls = conns.cls[usable]
    block(cls, np.arange(n_x), np.ones(n_x), np.full(n_c, -np.inf), np.full(n_c, float(k)))
    r = np.arange(n_y)
    block(
        np.concatenate([r, r]),
        np.concatenate([o_y + r, x_of[graph.connection[y_e]]]),
        np.concatenate([np.ones(n_y), -np.ones(n_y)]),
        np.full(n_y, -np.inf),
        np.zeros(n_y),
    )
    block(pj, o_y + r, np.ones(n_y), np.ones(n_pairs), np.ones(n_pairs))
    # d_i - d_j + M y <= M - c   (from a box state);   c y - d_j <= 0   (from the start)
    inner = ~from_start
    ri_, rs_ = r[inner], r[from_start]
    block(
        np.concatenate([ri_, ri_, ri_, rs_, rs_]),
        np.concatenate([o_d + pi[inner], o_d + pj[inner], o_y + ri_, o_y + rs_, o_d + pj[from_start]]),
        np.concatenate([np.ones(ri_.size), -np.ones(ri_.size), big_m[inner], ce[from_start], -np.ones(rs_.size)]),
        np.full(n_y, -np.inf),
        np.where(inner, big_m - ce, 0.0),
    )
    p = np.arange(n_pairs)
    block(
        np.concatenate([p, p]),
        np.concatenate([o_d + p, np.full(n_pairs, o_tau)]),
        np.concatenate([np.ones(n_pairs), -ref[s_all, j_all]]),
        np.full(n_pairs, -np.inf),
        np.zeros(n_pairs),
    )
    a = sp.vstack(rows).tocsr()
    c = np.zeros(n_var)
    c[o_tau] = 1.0
    integrality = np.zeros(n_var, dtype=np.int64)
    integrality[:n_x] = 1
    integrality[o_y:] = 1
    lb = np.zeros(n_var)
    ub = np.ones(n_var)
    lb[o_tau], ub[o_tau] = 1.0, t_up * (1 + 1e-9)
    lb[o_d:o_y] = ref[s_all, j_all]
    ub[o_d:o_y] = t_up * ref[s_all, j_all] * (1 + 1e-9)
    return _Program(
        c, integrality, Bounds(lb, ub), LinearConstraint(a, np.concatenate(lo), np.concatenate(hi)), n_x, usable
    )


def solve_mkscs(
    graph: NeighbourhoodGraph,
    k: int,
    *,
    time_limit_s: float = 60.0,
    max_variables: int | None = None,
    upper: float | None = None,
) -> ControlSetSolution:
    """The MKSCS of ``graph`` with at most ``k`` connections per start class (module docstring).

    The better of two heuristics, the greedy spanner and the set-cover spanner
    (:mod:`shared.control_sets.cover`), gives the upper bound ``t_up`` and the fallback
    (``method`` says which). When neither can stay
    within ``k``, ``t_up`` is the safe bound ``N max_b c_b / min_j c_s(j)`` (no simple path is
    longer) and there is no fallback. Raises :class:`InvalidInput` when no set of ``k``
    connections per start reaches every state of the box. A program of more than
    ``max_variables`` variables is not attempted (status ``"too_large"``: the fallback set);
    ``upper`` is handed to :func:`greedy_spanner`.
    """
    if not (isinstance(k, int) and k >= 1):
        raise InvalidInput("k", "a positive number of connections per start", k)
    if not time_limit_s > 0:
        raise InvalidInput("time_limit_s", "a positive number of seconds", time_limit_s)
    t0 = time.perf_counter()
    try:
        greedy: GreedyResult | None = greedy_spanner(graph, k, upper=upper)
    except InvalidInput:
        greedy = None
    greedy_tau = greedy.t_error if greedy is not None else np.inf
    g_thr = greedy.threshold if greedy is not None else np.inf
    cover = cover_spanner(graph, k, upper=greedy_tau)
    cover_tau = cover.t_error if cover is not None else np.inf
    fallback, heuristic = greedy, "greedy"
    if cover is not None and cover_tau < greedy_tau:
        fallback, heuristic = cover, "cover"
    g_tau = min(greedy_tau, cover_tau)  # the fallback's

    def done(
        chosen: BoolArray, tau: float, method: str, status: str, *, bound: float, n_var: int
    ) -> ControlSetSolution:
        gap = max(0.0, (tau - bound) / tau) if np.isfinite(tau) else np.inf
        return ControlSetSolution(
            chosen, k, tau, method, status, bound, gap, greedy_tau, time.perf_counter() - t0, n_var, g_thr, cover_tau
        )

    if fallback is not None and fallback.t_error <= 1.0 + 1e-12:  # every state at its reference cost
        return done(fallback.chosen, fallback.t_error, heuristic, "optimal", bound=1.0, n_var=0)
    s_all, j_all = graph.targets()
    finite = graph.cost[np.isfinite(graph.cost)]
    t_up = (
        g_tau
        if fallback is not None
        else graph.n_nodes * float(finite.max()) / float(graph.reference[s_all, j_all].min())
    )
    prog = _program(graph, k, t_up)
    n_var = int(prog.c.shape[0])
    if fallback is not None and max_variables is not None and n_var > max_variables:
        return done(fallback.chosen, g_tau, heuristic, "too_large", bound=1.0, n_var=n_var)
    left = max(0.1, time_limit_s - (time.perf_counter() - t0))
    res = milp(
        prog.c,
        integrality=prog.integrality,
        bounds=prog.bounds,
        constraints=prog.constraints,
        options={"time_limit": left, "mip_rel_gap": 1e-6, "presolve": True},
    )
    if res.status == 2 and fallback is None:
        raise InvalidInput("k", "a budget per start that reaches every state of the box", k)
    dual = getattr(res, "mip_dual_bound", None)
    bound = max(1.0, min(float(dual) if dual is not None and np.isfinite(dual) else 1.0, t_up))
    status = "optimal" if res.status == 0 else "time_limit"
    if res.x is not None:
        chosen = np.zeros(graph.cost.shape[0], dtype=np.bool_)
        chosen[prog.usable[np.asarray(res.x[: prog.n_x]) > 0.5]] = True
        tau = graph.t_error(chosen)
        if tau <= g_tau:
            return done(
                chosen, tau, "milp", status, bound=min(bound, tau) if status == "optimal" else bound, n_var=n_var
            )
    if fallback is None:
        return done(
            np.zeros(graph.cost.shape[0], dtype=np.bool_), np.inf, "none", "time_limit", bound=bound, n_var=n_var
        )
    return done(
        fallback.chosen, g_tau, heuristic, "heuristic_only" if res.x is None else status, bound=bound, n_var=n_var
    )
