"""Learning from corrections, Algorithm 7 of the thesis, over an explicit per-session state.

No initial specification is needed: weights start at the prior ``w0 = 1, u0 = 1`` (uniform).
Each iteration (lines 2-11):

1. :meth:`CorrectionsLearner.propose` samples a task of the active set ``Z`` uniformly and
   plans its optimal path ``P^k`` under the current ``[w^k, u^k]`` (line 5);
2. the operator returns a correction ``Q^k`` or "this is fine" (line 6);
3. :meth:`CorrectionsLearner.update`: "fine" removes the task from ``Z`` (line 8); a correction
   adds the half-space of eq. 9.10 and the weights are re-solved (line 11): the QP of
   eqs. 9.11-9.12 (``method="qp"``) or the naive rule of eq. 9.13 (``method="naive"``).

Proposition 5 (completeness) holds as the thesis proves it: no corrected path is shown again,
so Algorithm 7 ends after finitely many iterations, and each task's path is optimal *when* it
leaves ``Z``. A later correction of another task can change that task's optimum again, which the
algorithm never revisits. :meth:`CorrectionsLearner.revisit` closes that gap: a removed task whose
optimal path under the new weights differs (in features, Definition 3) from the one the operator
approved returns to ``Z``. With it, the session ends only when every task's optimal path under
the final weights was approved, i.e. ``Err = 0`` on the training tasks; it still ends, because
every correction removes a path for good and only corrections bring tasks back.

A correction no weights can explain (``Q`` at least as long in every cell and primitive as ``P``)
is set aside at once. When the corrections contradict each other (the QP is infeasible, e.g. an
imperfect operator) the oldest corrections are set aside until it is feasible again, as the deterministic learner
does with answers (thesis 5.5.3); the state lists them in ``dropped``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from shared.errors import Conflict, InvalidInput
from shared.learning.corrections.costmap import CorrectionSpace, planner_weights
from shared.learning.corrections.qp import CorrectionQP, QpInfeasible, QpOptimal, naive_update
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]
METHODS = ("qp", "naive")


@dataclass(frozen=True, eq=False)
class Correction:
    """One answered iteration: shown path features ``x_P = [phi(P), eta(P)]`` and the correction's."""

    iteration: int
    task_index: int
    x_p: FloatArray
    x_q: FloatArray


@dataclass(frozen=True, eq=False)
class Shown:
    """The path ``P^k`` shown in iteration ``k`` for task ``task_index``."""

    iteration: int
    task_index: int
    path: PlanResult


@dataclass(frozen=True, eq=False)
class CorrectionsState:
    """Everything Algorithm 7 knows after ``iteration`` iterations (``Psi``, ``Z``, ``[w^k, u^k]``)."""

    w: FloatArray
    u: FloatArray
    active: tuple[int, ...]
    corrections: tuple[Correction, ...] = ()
    iteration: int = 0
    dropped: tuple[int, ...] = ()  # iterations whose corrections contradicted later ones
    approved: tuple[tuple[int, FloatArray], ...] = ()  # (task, x_P) of every path found fine

    @property
    def done(self) -> bool:
        """``Z`` is empty (line 3): every task's shown path was fine."""
        return not self.active

    def weights(self) -> FloatArray:
        """Planner weights ``[w, u - 1]`` of the current estimate."""
        return planner_weights(self.w, self.u)


class CorrectionsLearner:
    """Algorithm 7 with the QP update (eqs. 9.11-9.12) or the naive one (eq. 9.13).

    Parameters
    ----------
    features:
        The cost map cells and motion primitives (``|M| + |B|`` weights): the features of the
        graph, or only their space (:class:`~shared.learning.corrections.costmap.CostMapSpace`).
    lam:
        ``lambda`` of eq. 9.12.
    eps:
        Margin of eq. 9.10 in cost units (metres of cell weight, seconds of primitive weight).
    """

    def __init__(
        self,
        features: CorrectionSpace,
        *,
        method: str = "qp",
        lam: float = 0.5,
        eps: float = 0.01,
        solver: str = "OSQP",
    ) -> None:
        if method not in METHODS:
            raise InvalidInput("method", "qp or naive", method)
        if not (np.isfinite(eps) and eps > 0):
            raise InvalidInput("eps", "a positive margin", eps)
        self.features, self.method, self.lam, self.eps = features, method, lam, eps
        self.qp = (
            CorrectionQP(
                features.n_cells, features.n_motions, features.cost_map.neighbour_pairs(), lam=lam, solver=solver
            )
            if method == "qp"
            else None
        )
        self.name = f"corrections:{method}" + (f":lambda={lam:g}" if method == "qp" else "")

    def start(self, n_tasks: int) -> CorrectionsState:
        """The uniform prior ``w0 = 1, u0 = 1`` with every training task in ``Z`` (line 1)."""
        if n_tasks < 1:
            raise InvalidInput("tasks", "at least one training task", n_tasks)
        f = self.features
        return CorrectionsState(np.ones(f.n_cells), np.ones(f.n_motions), tuple(range(n_tasks)))

    def propose(
        self, state: CorrectionsState, planner: Planner, tasks: Sequence[Task], rng: np.random.Generator
    ) -> Shown | None:
        """Line 5: a task sampled uniformly from ``Z`` and its optimal path under ``[w^k, u^k]``."""
        if state.done:
            return None
        if planner.dim != self.features.dim:
            raise InvalidInput("planner", f"a planner over the {self.features.dim} correction features", planner.dim)
        j = state.active[int(rng.integers(len(state.active)))]
        [[path]] = planner.plan_batch([tasks[j]], state.weights()[None, :])
        return Shown(state.iteration + 1, j, path)

    def update(self, state: CorrectionsState, shown: Shown, correction: PlanResult | None) -> CorrectionsState:
        """Lines 7-11: drop the task on "fine" (``None``), else learn from ``(P^k, Q^k)``."""
        if shown.iteration != state.iteration + 1:
            raise Conflict(f"the next iteration is {state.iteration + 1}, got an answer to {shown.iteration}")
        if correction is None:
            active = tuple(t for t in state.active if t != shown.task_index)
            approved = (*[a for a in state.approved if a[0] != shown.task_index], (shown.task_index, shown.path.phi))
            return replace(state, active=active, iteration=shown.iteration, approved=approved)
        c = Correction(shown.iteration, shown.task_index, shown.path.phi.copy(), correction.phi.copy())
        corrections = (*state.corrections, c)
        if self.method == "naive":
            f = self.features
            w = naive_update(state.w, f.split(c.x_p)[0], f.split(c.x_q)[0])
            return replace(state, w=w, corrections=corrections, iteration=shown.iteration)
        w, u, dropped = self.solve(corrections, state)
        return replace(state, w=w, u=u, corrections=corrections, iteration=shown.iteration, dropped=dropped)

    def revisit(self, state: CorrectionsState, planner: Planner, tasks: Sequence[Task]) -> CorrectionsState:
        """Return to ``Z`` every removed task whose optimal path is no longer the approved one."""
        back = []
        for j, x in state.approved:
            if j in state.active:
                continue
            [[path]] = planner.plan_batch([tasks[j]], state.weights()[None, :])
            if not np.allclose(path.phi, x, rtol=0.0, atol=1e-9):
                back.append(j)
        if not back:
            return state
        approved = tuple(a for a in state.approved if a[0] not in back)
        return replace(state, active=tuple(sorted((*state.active, *back))), approved=approved)

    def contradictory(self, c: Correction) -> bool:
        """No ``w >= 0, u >= 1`` makes ``Q`` cheaper than ``P``: ``x_Q - x_P >= 0`` in every component
        (then ``(x_Q - x_P) . [w, u] >= sum of its motion part >= 0 > -eps``)."""
        return bool(np.all(c.x_q - c.x_p >= 0.0))

    def rows(self, corrections: Sequence[Correction]) -> tuple[FloatArray, FloatArray]:
        """``a [w, u] <= b`` of eq. 9.10: rows ``x_Q - x_P``, right-hand sides ``-eps``."""
        if not corrections:
            return np.zeros((0, self.features.dim)), np.zeros(0)
        a = np.vstack([c.x_q - c.x_p for c in corrections])
        return a, np.full(a.shape[0], -self.eps)

    def solve(
        self, corrections: Sequence[Correction], state: CorrectionsState
    ) -> tuple[FloatArray, FloatArray, tuple[int, ...]]:
        """Eq. 9.11 over all corrections; the oldest are set aside while the QP is infeasible."""
        assert self.qp is not None
        dropped = list(state.dropped)
        for c in corrections:  # a correction no weights can explain alone never enters the QP
            if c.iteration not in dropped and self.contradictory(c):
                dropped.append(c.iteration)
        kept = [c for c in corrections if c.iteration not in dropped]
        while kept:
            result = self.qp.solve(*self.rows(kept))
            if isinstance(result, QpOptimal):
                return result.w, result.u, tuple(dropped)
            if not isinstance(result, QpInfeasible):
                return state.w, state.u, tuple(dropped)  # solver trouble: keep the last estimate
            dropped.append(kept.pop(0).iteration)
        return np.ones(self.features.n_cells), np.ones(self.features.n_motions), tuple(dropped)
