"""Simulated correctors of thesis 9.3: optimal and uniform users.

Both know hidden weights ``[w*, u*]`` and follow Assumption 2: shown a path ``P`` whose cost
``c(P, w*, u*)`` exceeds the optimum by more than ``tol``, they return a correction ``Q`` with
``c(Q, w*, u*) < c(P, w*, u*) - tol``; otherwise "this is fine" (``None``). ``tol`` is the
learner's margin ``eps``, so the hidden weights always satisfy eq. 9.10.

* :class:`OptimalCorrector` returns the optimal path under ``[w*, u*]``.
* :class:`UniformCorrector` returns the optimal path for weights ``[w_bar, u_bar]`` drawn in the
  box between the learner's weights ``[w, u]`` (for which ``P`` is optimal) and the hidden ones,
  ``min(w_i, w*_i) <= w_bar_i <= max(w_i, w*_i)`` (thesis 9.3). The thesis draws them by a random
  walk in that box; the box is sampled here directly, uniformly, which is the walk's stationary
  distribution. A drawn ``Q`` that is not cheaper than ``P`` under the hidden weights (the box
  does not guarantee it) is redrawn, at most ``tries`` times, then the optimal path is returned;
  ``fallbacks`` counts those.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from shared.learning import defaults
from shared.learning.corrections.features import planner_weights
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]


def hidden_cost(path: PlanResult, v_star: FloatArray) -> float:
    """``c(P, w*, u*) = t(P) + [phi(P), eta(P)] . [w*, u* - 1]`` (eq. 9.5)."""
    return float(path.travel_time + path.phi @ v_star)


@dataclass
class OptimalCorrector:
    """Returns the user-optimal path as the correction."""

    w_star: FloatArray
    u_star: FloatArray
    tol: float = defaults.CORRECTION_EPS  # eps of eq. 9.10, cost units (seconds)
    _optimum: dict[str, PlanResult] = field(default_factory=dict)

    @property
    def v_star(self) -> FloatArray:
        """The hidden weights as the planner takes them: ``[w*, u* - 1]`` (eq. 9.5 with ``t(P)`` apart)."""
        return planner_weights(self.w_star, self.u_star)

    def optimum(self, planner: Planner, task: Task) -> PlanResult:
        """The optimal path ``P*`` of ``task`` under the hidden weights (planned once per task)."""
        if task.task_id not in self._optimum:
            [[best]] = planner.plan_batch([task], self.v_star[None, :])
            self._optimum[task.task_id] = best
        return self._optimum[task.task_id]

    def error(self, planner: Planner, task: Task, path: PlanResult) -> float:
        """Relative error ``c(P, w*, u*) / c(P*, w*, u*) - 1`` (eq. 9.6 for one task)."""
        v = self.v_star
        return hidden_cost(path, v) / hidden_cost(self.optimum(planner, task), v) - 1.0

    def needs_correction(self, planner: Planner, task: Task, shown: PlanResult) -> bool:
        """Assumption 2's test: ``c(P, w*, u*) > c(P*, w*, u*) + tol`` (eq. 9.5 costs, seconds)."""
        v = self.v_star
        return hidden_cost(shown, v) > hidden_cost(self.optimum(planner, task), v) + self.tol

    def correct(
        self,
        planner: Planner,
        task: Task,
        shown: PlanResult,
        learned: tuple[FloatArray, FloatArray],
        rng: np.random.Generator,
    ) -> PlanResult | None:
        """The correction ``Q`` of the shown path ``P``: ``P*`` when :meth:`needs_correction`, else None.

        Parameters
        ----------
        planner : Planner
            Plans on the corrections features (weights ``[w, u - 1]``).
        task : Task
            The task ``P`` was planned for.
        shown : PlanResult
            The path ``P`` shown (optimal for the learner's weights).
        learned : tuple of arrays
            The learner's ``(w, u)``; unused by this corrector.
        rng : numpy.random.Generator
            Unused by this corrector.

        Returns
        -------
        PlanResult or None
            The optimal path under the hidden weights, or None ("this is fine").
        """
        return self.optimum(planner, task) if self.needs_correction(planner, task, shown) else None


@dataclass
class UniformCorrector(OptimalCorrector):
    """Returns the optimal path of weights drawn between the learner's and the hidden ones."""

    tries: int = 8
    fallbacks: int = 0
    corrections: int = 0

    def correct(
        self,
        planner: Planner,
        task: Task,
        shown: PlanResult,
        learned: tuple[FloatArray, FloatArray],
        rng: np.random.Generator,
    ) -> PlanResult | None:
        """The correction ``Q`` of ``P`` for weights drawn between the learner's and the hidden ones (9.3).

        ``tries`` weights ``v_bar ~ U[min(v, v*), max(v, v*)]`` (elementwise; ``v = [w, u - 1]``
        the learner's, ``v* = [w*, u* - 1]`` the hidden ones) are planned in one batch; the first
        path with ``c(Q, w*, u*) < c(P, w*, u*) - tol`` (eq. 9.5, seconds) is the correction.
        When none is, the optimal path ``P*`` is returned and :attr:`fallbacks` counts it.

        Parameters
        ----------
        planner : Planner
            Plans on the corrections features.
        task : Task
            The task ``P`` was planned for.
        shown : PlanResult
            The path ``P`` shown.
        learned : tuple of arrays
            The learner's ``(w, u)``, for which ``P`` is optimal.
        rng : numpy.random.Generator
            Source of the drawn weights.

        Returns
        -------
        PlanResult or None
            The correction, or None when ``P`` is within ``tol`` of the optimum ("this is fine").
        """
        if not self.needs_correction(planner, task, shown):
            return None
        self.corrections += 1
        v_star, v = self.v_star, planner_weights(*learned)
        limit = hidden_cost(shown, v_star) - self.tol
        lo, hi = np.minimum(v, v_star), np.maximum(v, v_star)
        draws = rng.uniform(lo, hi, (self.tries, v.size))
        for row in planner.plan_batch([task], draws):
            if hidden_cost(row[0], v_star) < limit:
                return row[0]
        self.fallbacks += 1
        return self.optimum(planner, task)
