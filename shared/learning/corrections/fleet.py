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

    def zones(self, state: SessionState) -> list[ProposedRule]:
        """The learned penalty areas as rules, each one polygon with one weight in s per m.

        The areas are :func:`penalty_zones` of the learned ``w``, left out the cells a correction
        drives in; their weights are fitted by :func:`fit_zone_weights` (the QP's cell weights are
        the least change that makes each correction cheaper *with* the other cells and the motion
        weights, which rules cannot carry).
        """
        s = self.learned(state)
        kept = [c for c in s.corrections if c.iteration not in s.dropped]
        used = np.zeros(self.space.n_cells, dtype=bool)
        for c in kept:
            used |= self.space.split(c.x_q)[0] > 0
        zones = penalty_zones(self.space, np.where(used, np.minimum(s.w, 1.0), s.w))
        return fit_zone_weights(self.space, zones, kept, self.learner.eps)


def fit_zone_weights(
    space: CorrectionSpace, zones: list[ProposedRule], corrections: Sequence[Correction], eps: float
) -> list[ProposedRule]:
    """Zone weights ``omega >= 0`` (s per m inside) under which each correction stays cheaper, by LP.

    A zone's feature of a path is its metres in the zone's cells, ``z_k(P) = sum_{j in k} phi_j(P)``
    (eq. 9.3), and ``t(P) = sum_l eta_l(P)`` (each edge is one primitive, eq. 9.4). The LP is

        min  sum_k omega_k + M sum_i s_i
        s.t. (z(Q_i) - z(P_i)) . omega - s_i <= t(P_i) - t(Q_i) - eps,   0 <= omega <= 100,  s >= 0,

    the least weights making every correction ``Q_i`` cheaper than its shown path ``P_i`` under the
    zones alone (eq. 9.10 with one weight per zone), a correction the zones cannot explain paying
    ``M = 1000`` per second it misses by. Zones left at weight 0 are dropped.
    """
    if not zones or not corrections:
        return []
    z = np.array([[space.split(x)[0][zone.cells].sum() for zone in zones] for c in corrections for x in (c.x_p, c.x_q)])
    t = np.array([space.split(x)[1].sum() for c in corrections for x in (c.x_p, c.x_q)])
    zp, zq, tp, tq = z[0::2], z[1::2], t[0::2], t[1::2]
    k, n = len(zones), len(corrections)
    cost = np.concatenate([np.ones(k), np.full(n, 1000.0)])
    a_ub = np.hstack([zq - zp, -np.eye(n)])
    res = linprog(cost, A_ub=a_ub, b_ub=tp - tq - eps, bounds=[(0.0, 100.0)] * k + [(0.0, None)] * n, method="highs")
    if res.status != 0 or res.x is None:
        return []
    omega = np.asarray(res.x[:k], dtype=np.float64)
    return [replace(zone, weight=float(w)) for zone, w in zip(zones, omega, strict=True) if w > 1e-9]
