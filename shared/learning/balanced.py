"""Among the most conservative weights, those that share what the answers allow (a tie-break of 5.3.2).

The revision writes ``argmax sum_i s_i w_i / S_i`` over F (:func:`~shared.learning.deterministic.
conservative_weights`). That LP's optimum is a vertex, and where an answer bounds only a sum of
weights ("about the same" to a pair that differs in four lanes and a zone: ``sum_i d_i w_i =
t_b - t_a``) every point of the face is equally conservative, and the vertex puts the whole sum
on one rule and 0 on the others: robots would then drive against three lanes whenever that
saves any time, which no answer asked for. So among the optimal points the revision takes the
one whose smallest share ``s_i w_i / m_i`` is largest, ``m_i = max_F s_i w_i`` (each rule's
weight as a fraction of the most the answers allow it), and then again the most conservative
point whose shares are all at least that. Three small LPs, in the scaled variables of
:class:`~shared.learning.feasible.FeasibleSetLP`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from shared.learning.deterministic import consistent_rows
from shared.learning.feasible import FeasibleSetLP, FloatArray, LpOptimal
from shared.learning.session import SessionState

OPTIMAL_TOL = 1e-7
"""Relative slack on the first LP's optimum that the tie-break may use (HiGHS' own feasibility tolerance)."""


def shares_cap(
    lp: FeasibleSetLP, signs: FloatArray, a: FloatArray, b: FloatArray, among: npt.NDArray[np.bool_]
) -> FloatArray:
    """``m_i = max_{w in F} s_i w_i`` for ``i`` in ``among``, 0 elsewhere (two LPs per rule at most;
    the session's LP remembers them). Seconds per unit of each constraint's feature."""
    cap = np.zeros(lp.dim)
    for i in np.flatnonzero(among):
        e = np.zeros(lp.dim)
        e[i] = -signs[i]
        r = lp.solve(e, a, b)
        if isinstance(r, LpOptimal):
            cap[i] = max(float(signs[i] * r.w[i]), 0.0)
    return cap


def balance(
    lp: FeasibleSetLP, objective: FloatArray, a: FloatArray, b: FloatArray, *, optimum: FloatArray, cap: FloatArray
) -> FloatArray:
    """The optimum of ``min objective . w`` over F whose smallest share is largest.

    With ``z = w / S`` (the LP's scaling) and ``s_i = -sign(objective_i)``:

    1. ``t* = max t`` s.t. ``A w <= b``, ``objective . w <= objective . optimum + tol``,
       ``s_i w_i >= t m_i`` for every ``i`` with ``m_i = cap_i > 0``, ``0 <= t <= 1``;
    2. ``argmin objective . w`` s.t. ``A w <= b`` and ``s_i w_i >= t* m_i`` (bounds).

    ``optimum`` solves ``min objective . w`` over F; it is returned unchanged when no rule has a
    cap, when ``t* = 0`` (some rule can only be 0 there) or when a solve fails. Weights in seconds
    per unit of each constraint's feature.
    """
    pick = cap > 1e-9
    if not bool(pick.any()):
        return optimum
    scale = lp.scale
    lo, hi = lp.lower / scale, lp.upper / scale
    a_z = a * scale[None, :]
    norms = np.maximum(np.linalg.norm(a_z, axis=1), 1e-12)
    a_z, b_z = a_z / norms[:, None], b / norms
    c = objective * scale
    c = c / max(float(np.abs(c).max()), 1e-12)
    best = float(c @ (optimum / scale))
    signs = -np.sign(objective)
    idx = np.flatnonzero(pick)
    n = lp.dim
    floors = np.zeros((idx.size, n + 1))  # -s_i S_i z_i / m_i + t <= 0
    floors[np.arange(idx.size), idx] = -signs[idx] * scale[idx] / cap[idx]
    floors[:, n] = 1.0
    rows = np.vstack([np.hstack([a_z, np.zeros((a_z.shape[0], 1))]), np.append(c, 0.0)[None, :], floors])
    rhs = np.concatenate([b_z, [best + OPTIMAL_TOL * max(1.0, abs(best))], np.zeros(idx.size)])
    first = linprog(
        np.append(np.zeros(n), -1.0),
        A_ub=rows,
        b_ub=rhs,
        bounds=[*zip(lo, hi, strict=True), (0.0, 1.0)],
        method="highs",
    )
    if first.status != 0 or first.x is None or float(first.x[n]) <= 1e-9:
        return optimum
    t = float(first.x[n]) * (1.0 - OPTIMAL_TOL)
    floor = t * cap[idx] / scale[idx]
    lo2, hi2 = lo.copy(), hi.copy()
    up = signs[idx] > 0
    lo2[idx[up]] = np.maximum(lo[idx[up]], floor[up])  # a penalty at least its share
    hi2[idx[~up]] = np.minimum(hi[idx[~up]], -floor[~up])  # a reward at least as strong as its share
    second = linprog(c, A_ub=a_z, b_ub=b_z, bounds=list(zip(lo2, hi2, strict=True)), method="highs")
    if second.status != 0 or second.x is None:
        return optimum
    return np.asarray(np.clip(second.x * scale, lp.lower, lp.upper), dtype=np.float64)


def balanced_weights(state: SessionState, among: npt.NDArray[np.bool_], lp: FeasibleSetLP | None = None) -> FloatArray:
    """:func:`~shared.learning.deterministic.conservative_weights` with the tie-break of
    :func:`balance` over the rules in ``among`` (those some answer touched): the weights the
    revision writes there. Seconds per unit of each constraint's feature."""
    cfg = state.config
    lp = lp if lp is not None else FeasibleSetLP(cfg.lower, cfg.upper)
    feasible = consistent_rows(lp, state)
    signs = np.where(cfg.upper > 0, 1.0, -1.0)
    objective = -signs / lp.scale
    r = lp.solve(objective, feasible.a, feasible.b)
    if not isinstance(r, LpOptimal):
        return state.estimate()
    cap = shares_cap(lp, signs, feasible.a, feasible.b, among)
    return balance(lp, objective, feasible.a, feasible.b, optimum=r.w, cap=cap)
