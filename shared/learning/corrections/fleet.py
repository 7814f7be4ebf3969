"""Learning from corrections as a fleet session's strategy (``corrections``, thesis Algorithm 7).

The session needs no initial specification: it plans on the lattice's cost-map cells and motion
primitives (features of thesis 9.1, planner weights ``v = [w, u - 1]``, prior ``w = u = 1``).
Each query shows one path, the current optimum ``P^k`` of a task sampled uniformly from the
active set ``Z`` (line 5); the operator corrects it or answers ``fine`` (line 7: the task leaves
``Z``). A correction adds the half-space of eq. 9.10 and the QP of eqs. 9.11-9.12 gives the new
weights (line 11).

The learning state is folded from the session's answers (:class:`CorrectionsLearner` over the
logged shown paths and corrections), each answer once, so a restarted learner rebuilds it from
the log. ``Z`` is Algorithm 7's active set plus every task found fine whose optimum under the
current weights is no longer the path approved (:meth:`CorrectionsLearner.revisit`, planned when
the next query is chosen): the session ends when every task's optimal path was approved.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from shared.errors import InvalidInput
from shared.learning.corrections.costmap import CorrectionSpace
from shared.learning.corrections.learner import Correction, CorrectionsLearner, CorrectionsState, Shown
from shared.learning.corrections.proposal import ProposedRule, penalty_zones
from shared.learning.state import Candidate, Query, SessionState
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]
NAME = "corrections"


class FleetCorrections:
    """The ``Strategy`` of a corrections session: one object per session, its QP warm between answers."""

    name = NAME

    def __init__(self, space: CorrectionSpace, *, lam: float, eps: float) -> None:
        self.space = space
        self.learner = CorrectionsLearner(space, method="qp", lam=lam, eps=eps)
        self._state: CorrectionsState | None = None
        self._folded = 0

    def learned(self, state: SessionState) -> CorrectionsState:
        """Algorithm 7's state after the session's answers (each answer folded once)."""
        if self._state is None or self._folded > state.answers:
            self._state, self._folded = self.learner.start(len(state.config.tasks)), 0
        fixes = {c.iteration: c for c in state.corrections}
        for it in range(self._folded + 1, state.answers + 1):
            task, a, _, choice = state.answered[it - 1]
            q = fixes[it].q.result if choice == "correct" else None
            self._state = self.learner.update(self._state, Shown(it, task, a.result), q)
            self._folded = it
        return self._state

    def propose(self, state: SessionState, planner: Planner) -> Query | None:
        """Line 5: the optimum under ``[w^k, u^k]`` of a task sampled from ``Z`` (None: ``Z`` is empty)."""
        if planner.dim != self.space.dim:
            raise InvalidInput("planner", f"a planner over the {self.space.dim} cells and primitives", planner.dim)
        cfg = state.config
        active = self.learner.revisit(self.learned(state), planner, cfg.tasks)
        rng = np.random.default_rng([cfg.seed, state.answers + 1])
        shown = self.learner.propose(active, planner, cfg.tasks, rng)
        if shown is None:
            return None
        c = Candidate(active.weights(), shown.path)
        return Query(state.answers + 1, shown.task_index, c, c, single=True)

    def final_weights(self, state: SessionState) -> FloatArray:
        """The planner weights ``[w, u - 1]`` of the current estimate."""
        return self.learned(state).weights()

    def summary(self, state: SessionState, *, detail: bool = False) -> dict[str, object]:
        """The learned cost map and motion weights, and the corrections set aside as contradictory."""
        s = self.learned(state)
        cm = self.space.cost_map
        cost_map: dict[str, Any] = {
            "origin": list(cm.origin),
            "cell_m": cm.cell_m,
            "shape": list(cm.shape),
            "rc": cm.rc.tolist(),
            "w": s.w.tolist(),
            "motions": list(self.space.motion_names),
            "u": s.u.tolist(),
        }
        return {"conflicts": list(s.dropped), "cost_map": cost_map}

    def contradiction(self, state: SessionState, query: Query, choice: str) -> str | None:
        """None: a correction or "fine" is the operator's own statement, and the QP sets aside the
        oldest corrections that contradict newer ones (Algorithm 7 has no pair to ask again)."""
        return None

    def zones(self, state: SessionState, planner: Planner | None = None) -> list[ProposedRule]:
        """The learned penalty areas as rules, each one polygon with one weight in s per m.

        The areas are :func:`penalty_zones` of the learned ``w``, left out the cells a correction
        drives in; their weights are fitted by :func:`fit_zone_weights` (the QP's cell weights are
        the least change that makes each correction cheaper *with* the other cells and the motion
        weights, which rules cannot carry). With ``planner`` (the session's, on these cells), the
        fit also keeps each task's approved path the cheapest under the zones alone.
        """
        s = self.learned(state)
        kept = [c for c in s.corrections if c.iteration not in s.dropped]
        used = np.zeros(self.space.n_cells, dtype=bool)
        for c in kept:
            used |= self.space.split(c.x_q)[0] > 0
        zones = penalty_zones(self.space, np.where(used, np.minimum(s.w, 1.0), s.w))
        approved = None
        if planner is not None:
            approved = [(t, b.result) for t, b in zip(state.config.tasks, state.best, strict=True)]
        return fit_zone_weights(self.space, zones, kept, self.learner.eps, planner=planner, approved=approved)


ZONE_FIT_ROUNDS = 6
"""Rounds of planning and refitting that keep approved paths the cheapest under the zones."""

ZONE_MARGIN = 0.01
"""Share of a path's time by which the path preferred must stay cheaper under the zones: the
zones are measured on polygons, the cost map on cells, and a path along a cell's edge is in
one and not the other, so a fit that only just prefers it would not survive the change of
measure."""


def fit_zone_weights(
    space: CorrectionSpace,
    zones: list[ProposedRule],
    corrections: Sequence[Correction],
    eps: float,
    *,
    planner: Planner | None = None,
    approved: Sequence[tuple[Task, PlanResult]] | None = None,
) -> list[ProposedRule]:
    """Zone weights ``omega >= 0`` (s per m inside) under which each correction stays cheaper, by LP.

    A zone's feature of a path is its metres in the zone's cells, ``z_k(P) = sum_{j in k} phi_j(P)``
    (eq. 9.3), and ``t(P) = sum_l eta_l(P)`` (each edge is one primitive, eq. 9.4). The LP is

        min  sum_k omega_k + M sum_i s_i
        s.t. (z(Q_i) - z(P_i)) . omega - s_i <= t(P_i) - t(Q_i) - eps - m t(P_i),   0 <= omega <= 100,  s >= 0,

    the least weights making every correction ``Q_i`` cheaper than its shown path ``P_i`` under the
    zones alone (eq. 9.10 with one weight per zone; ``m`` is :data:`ZONE_MARGIN`), a correction
    the zones cannot explain paying ``M = 1000`` per second it misses by.

    With a ``planner`` on these cells and the ``approved`` path ``B_j`` of each task, rows are
    generated as in eq. 9.10: each round plans every task under the zones alone (cell weights
    ``omega_k`` inside zone ``k``, 0 elsewhere, motion weights 1), adds ``(z(B_j) - z(R_j)) .
    omega - s <= t(R_j) - t(B_j) - eps - m t(R_j)`` for each optimum ``R_j`` cheaper than
    ``B_j``, and refits (at most :data:`ZONE_FIT_ROUNDS` rounds), so that robots planned on the
    accepted zones drive the paths the operator approved. Zones left at
    weight 0 are dropped.
    """
    if not zones or not corrections:
        return []
    rows = [(*_cells_time(space, c.x_q), *_cells_time(space, c.x_p)) for c in corrections]
    omega = _fit(zones, rows, eps)
    for _ in range(ZONE_FIT_ROUNDS if approved else 0):
        if omega is None or planner is None:
            break
        w = np.zeros(space.dim)
        for zone, wk in zip(zones, omega, strict=True):
            w[zone.cells] = wk
        tasks = [t for t, _ in approved or ()]
        found = planner.plan_batch(tasks, w[None, :])[0]
        new = []
        for (_, best), r in zip(approved or (), found, strict=True):
            b_cells, b_time = _cells_time(space, best.phi)
            if r.cost < b_time + float(_zone_metres(zones, b_cells) @ omega) - 1e-9:
                new.append((b_cells, b_time, *_cells_time(space, r.phi)))
        if not new:
            break
        rows += new
        omega = _fit(zones, rows, eps)
    if omega is None:
        return []
    return [replace(zone, weight=float(w)) for zone, w in zip(zones, omega, strict=True) if w > 1e-9]


def _cells_time(space: CorrectionSpace, x: FloatArray) -> tuple[FloatArray, float]:
    """A path's metres per cell and its time ``t = sum_l eta_l`` from its correction features."""
    cells, motions = space.split(x)
    return cells, float(motions.sum())


def _zone_metres(zones: list[ProposedRule], cells_metres: FloatArray) -> FloatArray:
    return np.array([cells_metres[zone.cells].sum() for zone in zones], dtype=np.float64)


def _fit(
    zones: list[ProposedRule], rows: Sequence[tuple[FloatArray, float, FloatArray, float]], eps: float
) -> FloatArray | None:
    """The LP of :func:`fit_zone_weights` over rows ``(cells of Q, t(Q), cells of P, t(P))``: ``Q``
    cheaper than ``P`` by ``eps + ZONE_MARGIN t(P)``; None when HiGHS finds no solution."""
    zq = np.array([_zone_metres(zones, q) for q, _, _, _ in rows])
    zp = np.array([_zone_metres(zones, p) for _, _, p, _ in rows])
    tq = np.array([t for _, t, _, _ in rows])
    tp = np.array([t for _, _, _, t in rows])
    k, n = len(zones), len(rows)
    cost = np.concatenate([np.ones(k), np.full(n, 1000.0)])
    a_ub = np.hstack([zq - zp, -np.eye(n)])
    b_ub = tp - tq - eps - ZONE_MARGIN * tp
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=[(0.0, 100.0)] * k + [(0.0, None)] * n, method="highs")
    if res.status != 0 or res.x is None:
        return None
    return np.asarray(res.x[:k], dtype=np.float64)
