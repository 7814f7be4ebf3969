"""Revised weights that keep each task's approved path the cheapest (thesis 5.3.2, rows by planning).

The most conservative weights the answers allow (:func:`~shared.learning.deterministic.conservative_weights`)
need not make a task's approved path optimal: F only says that the approved path is no costlier
than the paths it was compared with, and under the chosen point another path, never shown, can
be cheaper. Accepting the session would then send that robot a path nobody saw. So the revision
adds, for each task whose optimum under the current weights is not its approved path ``P*``, the
row of eq. 4.5 that keeps ``P*`` ahead of that optimum ``P`` by a margin, and solves again,
planning the tasks anew after each round (the constraint generation of eq. 9.10). Constraints no
answer touched keep their written weights, so a row's part on them moves to its right-hand side.
A task whose approved path no point of F keeps ahead is given up alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from shared.learning.balanced import balance, shares_cap
from shared.learning.deterministic import consistent_rows
from shared.learning.feasible import FeasibleSetLP, FloatArray, LpOptimal
from shared.learning.session import SessionState
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult

ROUNDS = 8
"""Rounds of planning and solving at most (a round plans every task once)."""
MARGIN_S = 0.5
"""Seconds by which an approved path is kept cheaper than a path that displaced it, where the
answers allow: at the margin's edge another unseen variant of that path is cheaper again, so a
tie margin alone makes the rounds chase variants one at a time."""
TIE_S = 1e-3
"""Seconds by which an approved path must stay cheaper than a path that displaced it, at least."""


def _rows(
    state: SessionState, paths: Sequence[PlanResult], w: FloatArray, touched: npt.NDArray[np.bool_]
) -> tuple[int, dict[int, tuple[FloatArray, float]]]:
    """Tasks off their approved path, and for each one some learned weight can help, its row
    ``(phi(P*) - phi(P))_T . w_T <= t(P) - t(P*) - (phi(P*) - phi(P))_U . w_U`` without its margin."""
    off = 0
    rows: dict[int, tuple[FloatArray, float]] = {}
    for task, (best_c, p) in enumerate(zip(state.best, paths, strict=True)):
        best = best_c.result
        if p.equivalent_to(best, tol=1e-6):
            continue
        off += 1
        d = best.phi - p.phi
        if not bool(np.any(d[touched] != 0)):  # no learned weight can change this comparison
            continue
        rhs = float(p.travel_time - best.travel_time - d[~touched] @ w[~touched])
        rows[task] = (np.where(touched, d, 0.0), rhs)
    return off, rows


def keep_approved(
    state: SessionState,
    weights: FloatArray,
    touched: npt.NDArray[np.bool_],
    planner: Planner,
    *,
    rounds: int = ROUNDS,
    lp: FeasibleSetLP | None = None,
) -> FloatArray:
    """Weights under which as many tasks of the session as possible plan their approved path.

    Starts from ``weights`` (the revision: conservative where ``touched``, as written elsewhere).
    Each round plans every task under the current weights; a task whose optimum ``P`` is not its
    approved path ``P*`` adds the row ``c_w(P*) <= c_w(P) - MARGIN_S`` (eq. 4.5 with a margin;
    every row at ``TIE_S`` where the margin leaves no weights), and the touched weights become
    ``argmax sum_i s_i w_i / S_i`` (thesis 5.3.2 with rewards kept) over F and the rows so far,
    shared among the rules a row bounds together (:func:`~shared.learning.balanced.balance`). A
    row that leaves no weights even at the tie (no point of F keeps that task's approved path
    ahead of ``P``) is not added and its task is given up: its robots get its optimum, and the
    other tasks still keep theirs. Stops when every task plans its approved path, when no row
    is left to add, or after ``rounds`` rounds; returns the weights, among those planned, with
    the fewest tasks off their approved path (the earliest of equals). Weights in seconds per
    unit of each constraint's feature. ``lp``: the session's LP if the caller has one (the solves
    that made ``weights`` are remembered there).
    """
    cfg = state.config
    if not bool(touched.any()):
        return weights
    lp = lp if lp is not None else FeasibleSetLP(cfg.lower, cfg.upper)
    feasible = consistent_rows(lp, state)
    objective = -np.where(cfg.upper > 0, 1.0, -1.0) / lp.scale

    def with_rows(rows: list[tuple[FloatArray, float]], margin: float) -> tuple[FloatArray, FloatArray]:
        return np.vstack([feasible.a, *(g for g, _ in rows)]), np.concatenate(
            [feasible.b, [h - margin for _, h in rows]]
        )

    cap = shares_cap(lp, -np.sign(objective), feasible.a, feasible.b, touched)

    def solve(rows: list[tuple[FloatArray, float]]) -> FloatArray | None:
        for margin in (MARGIN_S, TIE_S):
            a, b = with_rows(rows, margin)
            r = lp.solve(objective, a, b)
            if isinstance(r, LpOptimal):
                return balance(lp, objective, a, b, optimum=r.w, cap=cap)
        return None

    w = np.asarray(weights, dtype=np.float64).copy()
    kept_rows: list[tuple[FloatArray, float]] = []
    given_up: set[int] = set()
    fewest: tuple[int, FloatArray] | None = None  # (tasks off their approved path, weights)
    for k in range(rounds + 1):
        [paths] = planner.plan_batch(list(cfg.tasks), w[None, :])
        off, rows = _rows(state, paths, w, touched)
        if fewest is None or off < fewest[0]:
            fewest = (off, w)
        new = {task: row for task, row in rows.items() if task not in given_up}
        if off == 0 or k == rounds or not new:
            break
        r = solve([*kept_rows, *new.values()])
        if r is None:  # some rows leave no weights even at the tie: add them one at a time, giving up those that do
            for task, row in new.items():
                if lp.is_empty(*with_rows([*kept_rows, row], TIE_S)):
                    given_up.add(task)
                else:
                    kept_rows.append(row)
            r = solve(kept_rows)
        else:
            kept_rows.extend(new.values())
        if r is None:
            break
        w = np.where(touched, r, weights)
    return fewest[1] if fewest is not None else w
