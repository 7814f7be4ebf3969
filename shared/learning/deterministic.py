"""Deterministic specification revision (thesis chapters 4-5).

* **pi_minSearch** (Algorithm 3): ``w = argmin 1 . w`` over F; if its path was seen already, for
  every constraint the path uses invert that constraint's search direction (``c_i = -1``) and
  solve again; if all of those were seen too, fall back to pi_vertexSearch.
* **pi_vertexSearch** (Algorithm 2): depth-first search over the vertices of F, from the current
  best weight, through adjacent vertices, at most ``i_max`` vertices.
* **Task selection** (Algorithm 4): among a random subset L' of the tasks, pose the query whose
  new candidate saves the most time over the task's best path; the subset's candidates for
  ``argmin 1 . w`` are planned in one batch (in the fleet: in parallel on the pool).
* **Final weight** (5.3.2): ``argmax 1 . w`` over F, and each weight's interval over F.
* **Inconsistent answers** (5.5.3): when F is empty the oldest conflicting answers are dropped
  (in answer order) until it is not; the dropped iterations are reported.

"Seen" is equivalence (Definition 3): same travel time and violation vector as a path already
shown for that task.

The per-task searches are :class:`~shared.learning.task_search.TaskSearch`; the feasible set
after dropping contradictory answers, the final weights and the intervals are in
:mod:`shared.learning.consistent` (all importable from here too).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.learning import defaults
from shared.learning.consistent import answer_intervals, conservative_weights, consistent_rows
from shared.learning.feasible import FeasibleSetLP, LpInfeasible, LpOptimal
from shared.learning.session import Candidate, Query, SessionState, answer_rows
from shared.learning.task_search import TaskSearch
from shared.planning.protocol import Planner

__all__ = [
    "POLICIES",
    "Deterministic",
    "TaskSearch",
    "answer_intervals",
    "conservative_weights",
    "consistent_rows",
]

FloatArray = npt.NDArray[np.float64]
POLICIES = defaults.POLICIES


class Deterministic:
    """The thesis' deterministic strategy, policy ``minSearch`` or ``vertexSearch``."""

    def __init__(
        self,
        policy: str,
        subset: int = defaults.SUBSET,
        i_max: int = defaults.I_MAX,
        *,
        plan_budget: int = defaults.VERTEX_PLANS,
        seconds: float | None = defaults.VERTEX_SECONDS,
    ) -> None:
        if policy not in POLICIES:
            raise ValueError(policy)
        self.policy, self.subset, self.i_max = policy, subset, i_max
        self.plan_budget, self.seconds = plan_budget, seconds
        self.name = f"deterministic:{policy}"
        self.plans = 0
        self._lp: FeasibleSetLP | None = None

    def lp(self, state: SessionState) -> FeasibleSetLP:
        """The session's LP, built once (again only if the session's bounds differ)."""
        cfg = state.config
        lp = self._lp
        if lp is None or not (np.array_equal(lp.lower, cfg.lower) and np.array_equal(lp.upper, cfg.upper)):
            lp = self._lp = FeasibleSetLP(cfg.lower, cfg.upper)
        return lp

    def propose(self, state: SessionState, planner: Planner) -> Query | None:
        """The next query: task selection (thesis Algorithm 4) around the policy's search.

        F is ``l <= w <= u, A w <= b`` after dropping contradictory answers (5.5.3). The tasks
        are shuffled (seeded by the session's seed and the iteration); the first ``subset`` of
        them are L' (the remark to Algorithm 4), the others are searched only when L' yields no
        new path. ``w_min = argmin 1 . w`` over F is planned for every task of the group in one
        batch. Each task then tries the policy's cheap steps: minSearch, Algorithm 3 lines 2-15
        (``w_min``, then the direction ``c = 1, c_i = -1`` for each constraint ``i`` its path
        violates); ruleSearch, :meth:`TaskSearch.rule_search` and then those; vertexSearch,
        ``w_min`` alone. Only when no task of the group found a path not equivalent (Definition 3)
        to one shown for it, pi_vertexSearch (Algorithm 2; from ``w_min``, or from the task's best
        weight for vertexSearch) runs task by task up to the first that finds one. Of the tasks
        with a new path, the query is the one maximizing the time saved,
        ``t(P_best) - t(P_new)`` in seconds (Algorithm 4, line 7).

        Parameters
        ----------
        state : SessionState
            The session so far: configuration, answers, best and shown paths.
        planner : Planner
            Plans ``(tasks, weights)`` batches; the count of shortest paths planned is added to
            :attr:`plans`.

        Returns
        -------
        Query or None
            Iteration ``answers + 1``: the task's best path as ``a``, the new candidate as ``b``;
            None when F is empty or no task has a path left that was not shown.
        """
        cfg = state.config
        lp = self.lp(state)
        feasible = consistent_rows(lp, state)
        iteration = state.answers + 1
        rng = np.random.default_rng([cfg.seed, iteration])
        n = len(cfg.tasks)
        order = [int(i) for i in rng.permutation(n)]
        subset, rest = order[: min(self.subset, n)], order[min(self.subset, n) :]
        w_min = lp.solve(np.ones(cfg.dim), feasible.a, feasible.b)
        if isinstance(w_min, LpInfeasible) or not isinstance(w_min, LpOptimal):
            return None
        directions: dict[int, FloatArray | None] = {}
        for group in (subset, rest):
            if not group:
                continue
            [p_mins] = planner.plan_batch([cfg.tasks[i] for i in group], w_min.w[None, :])
            self.plans += len(group)
            searches = [
                TaskSearch(
                    planner,
                    state,
                    i,
                    lp,
                    feasible,
                    self.i_max,
                    plan_budget=self.plan_budget,
                    seconds=self.seconds,
                    directions=directions,
                )
                for i in group
            ]
            # The cheap steps first for every task of the subset (Algorithm 4); the vertex search only
            # when none of them found a new path.
            for phase in ("cheap", "vertex"):
                found: list[tuple[int, Candidate]] = []
                for search, p_min in zip(searches, p_mins, strict=True):
                    if phase == "cheap" and self.policy == "ruleSearch":
                        cand = search.rule_search(p_min) or search.min_search(w_min.w, p_min, fallback=False)
                    elif phase == "cheap":
                        cand = (
                            search.min_search(w_min.w, p_min, fallback=False)
                            if self.policy == "minSearch"
                            else search._first_new([w_min.w], [p_min])
                        )
                    else:
                        cand = search.vertex_search(w_min.w if self.policy != "vertexSearch" else None)
                    self.plans += search.plans
                    search.plans = 0
                    if cand is not None:
                        found.append((search.task_index, cand))
                        if phase == "vertex":
                            break
                if found:
                    i, cand = max(found, key=lambda ic: state.best[ic[0]].result.travel_time - ic[1].result.travel_time)
                    return Query(iteration, i, state.best[i], cand)
        return None

    def final_weights(self, state: SessionState) -> FloatArray:
        """:func:`conservative_weights` on the session's LP (thesis 5.3.2, rewards kept)."""
        return conservative_weights(state, self.lp(state))

    def contradiction(self, state: SessionState, query: Query, choice: str) -> str | None:
        """Whether the answer leaves no weights consistent with the answers that count (F empty)."""
        lp = self.lp(state)
        active, tags = state.active()
        new = answer_rows(query, choice, state.config.eps)
        a, b = np.vstack([active.a, new.a]), np.concatenate([active.b, new.b])
        if not lp.is_empty(a, b):
            return None
        if lp.is_empty(new.a, new.b):  # no earlier answer is to blame: the weights' bounds are
            return "no weights of the rules within their bounds explain it"
        rows = np.array([*tags, *([query.iteration] * new.b.size)], dtype=np.int64)
        against = []
        for it in sorted(set(tags)):  # the earliest answers whose removal makes room for this one
            against.append(it)
            keep = ~np.isin(rows, against)
            if not lp.is_empty(a[keep], b[keep]):
                break
        listed = ", ".join(str(i) for i in against)
        many = len(against) > 1
        return f"it contradicts the answer{'s' if many else ''} to iteration{'s' if many else ''} {listed}"

    def summary(self, state: SessionState, *, detail: bool = False) -> dict[str, object]:
        """Conflicts (5.5.3); with ``detail`` each weight's interval over F (2d LPs)."""
        lp = self.lp(state)
        feasible = consistent_rows(lp, state)
        out: dict[str, object] = {"conflicts": list(feasible.dropped)}
        if detail:
            out["intervals"] = answer_intervals(state, lp).tolist()
        return out
