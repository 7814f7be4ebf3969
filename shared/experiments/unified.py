"""Thesis 10.2 against chapter 5: the same deterministic sessions with and without corrections.

Both sessions run pi_minSearch with Algorithm 4 (|L'| = 5) on the same tasks against the same
hidden weights ``w_user``. The choice-only operator always picks the cheaper path (thesis 4.2.3).
The unified operator answers the same way unless *both* shown paths are more than ``threshold``
(relative, eq. 4.8) worse than its optimum; then it corrects: it returns its optimal path ``Q``,
which adds "Q better than A" and "Q better than B" (10.2) and becomes the task's best path.
Recorded per iteration: the mean relative error (eq. 4.8) of the tasks' best paths, the paths
robots drive.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from shared.learning import session as ls
from shared.learning.deterministic import Deterministic, consistent_rows
from shared.learning.feasible import LpOptimal
from shared.learning.operators import DeterministicOperator
from shared.learning.unified import correct
from shared.planning import InProcessPlanner
from shared.planning.accuracy import path_error
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]


@dataclass
class SessionRecord:
    errors: list[float] = field(default_factory=list)  # mean best-path error after 0..K answers
    corrections: int = 0
    choices: int = 0

    def iterations_to(self, target: float) -> int | None:
        """First iteration whose error is at most ``target`` (None: never within the budget)."""
        for k, e in enumerate(self.errors):
            if e <= target + 1e-12:
                return k
        return None


def run_session(
    planner: InProcessPlanner,
    tasks: list[Task],
    w_user: FloatArray,
    *,
    budget: int,
    seed: int,
    corrections: bool,
    threshold: float = 0.05,
    eps: float = 1e-6,
) -> SessionRecord:
    """One session of ``budget`` queries; ``corrections`` lets the operator correct (see the module)."""
    f = planner.features
    cfg = ls.SessionConfig(
        "cmp", "spec", 1, "h", tuple(tasks), {}, "deterministic:minSearch", budget, seed, f.lower, f.upper, eps
    )
    w0 = f.initial_weights()
    [p0] = planner.plan_batch(tasks, w0[None, :])
    state = ls.start(cfg, tuple(ls.Candidate(w0, r) for r in p0))
    [optima] = planner.plan_batch(tasks, w_user[None, :])
    strategy = Deterministic("minSearch")
    operator = DeterministicOperator(w_user)
    rec = SessionRecord()

    def error(i: int, r: PlanResult) -> float:
        return path_error(r, optima[i], w_user)

    def record() -> None:
        rec.errors.append(float(np.mean([error(i, c.result) for i, c in enumerate(state.best)])))

    record()
    while not state.done:
        q = strategy.propose(state, planner)
        if q is None:
            break
        state = ls.pose_query(state, q)
        i = q.task_index
        if corrections and min(error(i, q.a.result), error(i, q.b.result)) > threshold:
            state = _corrected(strategy, state, q, optima[i])
            rec.corrections += 1
        else:
            state = ls.answer(state, q.iteration, operator.answer(q))
            rec.choices += 1
        record()
    rec.errors += [rec.errors[-1]] * (budget + 1 - len(rec.errors))
    return rec


def _corrected(strategy: Deterministic, state: ls.SessionState, q: ls.Query, optimum: PlanResult) -> ls.SessionState:
    """Apply the correction; ``Q``'s weights are ``argmin 1 . w`` over the new F (a feasible point)."""
    state = correct(state, q.iteration, ls.Candidate(q.b.weights, optimum))
    lp = strategy.lp(state)
    eff = consistent_rows(lp, state)
    r = lp.solve(np.ones(state.config.dim), eff.a, eff.b)
    if not isinstance(r, LpOptimal):
        return state
    best = list(state.best)
    best[q.task_index] = ls.Candidate(r.w, optimum)
    return replace(state, best=tuple(best))
