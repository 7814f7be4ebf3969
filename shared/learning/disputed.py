"""What a dropped or outvoted answer and the answers that outweighed it actually disagree on.

The paths of a query can differ in many constraints (a drive across a depot breaks a dozen
lanes), but an answer set aside changes the bounds of only a few of them. For answer ``it``
(dropped as contradictory, thesis 5.5.3, or outvoted by its confirmations) this compares
``[min w_i, max w_i]`` over the feasible set F of the answers that count with the same over F
where ``it`` counts instead of its opponents: the answers to the same pair with another choice,
then, while F would still be empty, the newest answers that count. Only the constraints in which
its two paths differ are compared (two LPs each per set), so a note costs a few dozen LPs.
"""

from __future__ import annotations

import numpy as np

from shared.learning.deterministic import consistent_rows
from shared.learning.feasible import FeasibleSetLP
from shared.learning.session import Candidate, SessionState

TOL = 1e-6
"""Relative tolerance (of a constraint's bounds' width) within which two interval ends are equal."""


def _same(x: Candidate, y: Candidate) -> bool:
    return x.result.travel_time == y.result.travel_time and np.array_equal(x.result.phi, y.result.phi)


def _same_pair(state: SessionState, it: int, other: int) -> bool:
    t, a, b, _ = state.answered[it - 1]
    u, c, d, _ = state.answered[other - 1]
    return t == u and _same(a, c) and _same(b, d)


def disputed(state: SessionState, it: int, lp: FeasibleSetLP | None = None) -> list[int]:
    """The constraints answer ``it`` and the answers that outweighed it disagree on (module docstring).

    Parameters
    ----------
    state
        The session; ``it`` is one of its answered iterations (1-based).
    it
        A dropped or outvoted answer.
    lp
        The session's LP (its solves are remembered), or None for a new one.

    Returns
    -------
    list[int]
        Indices of the constraints whose interval over F differs with ``it`` counting, largest
        change (as a share of the constraint's bounds) first; when none differs (or the paths are
        not in the constraints' space), those the two paths differ in.
    """
    cfg = state.config
    _, pa, pb, choice = state.answered[it - 1]
    if pa.result.phi.size != cfg.dim:
        return []
    lp = lp if lp is not None else FeasibleSetLP(cfg.lower, cfg.upper)
    apart = [int(i) for i in np.flatnonzero(np.abs(pa.result.phi - pb.result.phi) > 1e-9)]
    active, tags = state.active()
    held = consistent_rows(lp, state).dropped
    rows = np.array(tags, dtype=np.int64)
    counting = ~np.isin(rows, [*held, it])
    mine = np.array([t == it for t in state.row_answer], dtype=bool)
    a_it, b_it = state.feasible.a[mine], state.feasible.b[mine]
    against = {
        t for t in set(rows[counting].tolist()) if _same_pair(state, it, t) and state.answered[t - 1][3] != choice
    }
    keep = counting & ~np.isin(rows, list(against))
    newest = sorted(set(rows[keep].tolist()), reverse=True)
    while lp.is_empty(np.vstack([active.a[keep], a_it]), np.concatenate([active.b[keep], b_it])) and newest:
        keep &= rows != newest.pop(0)
    a_with, b_with = np.vstack([active.a[keep], a_it]), np.concatenate([active.b[keep], b_it])
    a_now, b_now = active.a[counting], active.b[counting]
    change = {}
    for i in apart:
        width = max(1.0, float(cfg.upper[i] - cfg.lower[i]))
        now, alt = lp.interval(i, a_now, b_now), lp.interval(i, a_with, b_with)
        moved = max(abs(now[0] - alt[0]), abs(now[1] - alt[1])) / width
        if moved > TOL:
            change[i] = moved
    return sorted(change, key=lambda i: -change[i]) if change else apart
