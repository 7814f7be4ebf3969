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
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from shared.learning import defaults
from shared.learning.feasible import FeasibleSetLP, LpInfeasible, LpOptimal
from shared.learning.polytope import adjacent_vertices, stack, to_vertex, vertex_basis
from shared.learning.session import Candidate, Query, SessionState, answer_rows, prior_upper
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult

FloatArray = npt.NDArray[np.float64]
POLICIES = defaults.POLICIES
BATCH = 8  # vertices planned together by pi_vertexSearch


def path_key(r: PlanResult) -> tuple[float, tuple[float, ...]]:
    """The equivalence class of a path (thesis Definition 3): ``(t(P), phi(P))`` rounded to 1e-6.

    Two paths with the same key have the same cost ``c(P, w) = phi(P) . w + t(P)`` (eq. 4.3) for
    every weight ``w``, so a search counts a path as seen when a path of its key was shown.

    Parameters
    ----------
    r : PlanResult
        A planned path: travel time ``t(P)`` in seconds and violation vector ``phi(P)``.

    Returns
    -------
    tuple
        ``(round(t, 6), tuple(round(phi_i, 6)))``.
    """
    return (round(r.travel_time, 6), tuple(np.round(r.phi, 6).tolist()))


@dataclass
class Effective:
    """The feasible set after recovery: rows kept, and the answers dropped to make it non-empty."""

    a: FloatArray
    b: FloatArray
    dropped: tuple[int, ...] = ()


def consistent_rows(lp: FeasibleSetLP, state: SessionState) -> Effective:
    """Drop the oldest answers that make F empty until it is not (thesis 5.5.3)."""
    active, tags = state.active()
    a, b, rows = active.a, active.b, np.array(tags, dtype=np.int64)
    if not lp.is_empty(a, b):
        return Effective(a, b)
    answers = sorted(set(rows.tolist()))
    newest = answers[-1]
    dropped: list[int] = []
    for it in answers:
        if it == newest:
            break
        dropped.append(it)
        keep = ~np.isin(rows, dropped)
        if not lp.is_empty(a[keep], b[keep]):
            return Effective(a[keep], b[keep], tuple(dropped))
    keep = rows == newest  # only the newest answer left: if it alone contradicts the bounds, drop it too
    if lp.is_empty(a[keep], b[keep]):
        return Effective(a[:0], b[:0], tuple(answers))
    return Effective(a[keep], b[keep], tuple(answers[:-1]))


def conservative_weights(state: SessionState, lp: FeasibleSetLP | None = None) -> FloatArray:
    """The most conservative weights the answers that count allow: ``argmax sum_i s_i w_i / S_i``
    over F (after dropping contradictory answers, 5.5.3), ``s_i`` +1 for a penalty and -1 for a
    reward, ``S_i = max(|l_i|, |u_i|, 1)``: penalties as high and lane rewards as strong as the
    answers permit. Thesis 5.3.2 takes ``argmax 1 . w``, which pushes every reward to 0, so robots
    would stop preferring lanes nobody asked about. With no answer these are ``w0``."""
    cfg = state.config
    lp = lp if lp is not None else FeasibleSetLP(cfg.lower, cfg.upper)
    feasible = consistent_rows(lp, state)
    signs = np.where(cfg.upper > 0, 1.0, -1.0)
    r = lp.solve(-signs / lp.scale, feasible.a, feasible.b)
    return r.w if isinstance(r, LpOptimal) else state.estimate()


def isolated_rules(state: SessionState, task_index: int) -> set[int]:
    """Penalties some answered pair of the task differed in alone (no other penalty differed)."""
    penalty = state.config.upper > 0
    out = set()
    for _, t, a, b, _ in state.evidence():
        if t == task_index:
            apart = np.nonzero((np.abs(a.result.phi - b.result.phi) > 1e-9) & penalty)[0]
            if apart.size == 1:
                out.add(int(apart[0]))
    return out


def answer_intervals(state: SessionState, lp: FeasibleSetLP | None = None) -> FloatArray:
    """``[min w_i, max w_i]`` over F for every i (2d LPs), a penalty's top clipped where it stops
    mattering (:func:`~shared.learning.session.prior_upper`): what the answers pinned down, in
    seconds per unit of violation. An interval's top at the clip means "at least its bottom"."""
    cfg = state.config
    lp = lp if lp is not None else FeasibleSetLP(cfg.lower, cfg.upper)
    feasible = consistent_rows(lp, state)
    lo, hi = lp.intervals(feasible.a, feasible.b)
    cap = prior_upper(state)
    return np.column_stack([np.minimum(lo, cap), np.minimum(hi, cap)])


@dataclass
class TaskSearch:
    """pi_minSearch / pi_vertexSearch for one task, counting shortest-path calls."""

    planner: Planner
    state: SessionState
    task_index: int
    lp: FeasibleSetLP
    feasible: Effective
    i_max: int = defaults.I_MAX
    plan_budget: int = defaults.VERTEX_PLANS
    seconds: float | None = defaults.VERTEX_SECONDS
    plans: int = 0
    seen: set[tuple[float, tuple[float, ...]]] = field(default_factory=set)
    directions: dict[int, FloatArray | None] = field(default_factory=dict)  # shared by the tasks of one query

    def __post_init__(self) -> None:
        self.seen = {path_key(self.state.best[self.task_index].result)}
        self.seen |= {path_key(c.result) for t, c in self.state.shown if t == self.task_index}

    def _plan(self, weights: Sequence[FloatArray]) -> list[PlanResult]:
        task = self.state.config.tasks[self.task_index]
        self.plans += len(weights)
        return [row[0] for row in self.planner.plan_batch([task], np.vstack(weights))]

    def _first_new(
        self, weights: Sequence[FloatArray], results: Sequence[PlanResult] | None = None
    ) -> Candidate | None:
        """The first weight (in order) whose path was not seen; the paths before it become seen."""
        results = results if results is not None else self._plan(weights)
        for w, r in zip(weights, results, strict=True):
            if path_key(r) not in self.seen:
                return Candidate(np.asarray(w), r)
            self.seen.add(path_key(r))
        return None

    def _first_new_lazily(self, weights: Iterable[FloatArray]) -> Candidate | None:
        """:meth:`_first_new`, planning 1, then 2, 4, ... weights at a time: the same candidate,
        without planning (or, from an iterator, computing) the weights after it (the first
        weight's path is usually new already)."""
        it, size = iter(weights), 1
        while chunk := list(itertools.islice(it, size)):
            found = self._first_new(chunk)
            if found is not None:
                return found
            size *= 2
        return None

    def inverted(self, i: int) -> FloatArray | None:
        """``argmin c . w`` with ``c = 1`` but ``c_i = -1`` (Algorithm 3, lines 8-13), solved once per query."""
        if i not in self.directions:
            c = np.ones(self.state.config.dim)
            c[i] = -1.0
            r = self.lp.solve(c, self.feasible.a, self.feasible.b)
            self.directions[i] = r.w if isinstance(r, LpOptimal) else None
        return self.directions[i]

    def min_search(self, w_min: FloatArray, p_min: PlanResult, *, fallback: bool = True) -> Candidate | None:
        """Algorithm 3 with k = 1; ``w_min``/``p_min`` are the shared ``argmin 1 . w`` and its path.

        With ``fallback=False`` it stops before pi_vertexSearch (line 18), which the caller then runs
        only if no task of the subset found a candidate the cheap way.
        """
        found = self._first_new([w_min], [p_min])
        if found is not None:
            return found
        directions = (w for i in np.nonzero(p_min.phi != 0)[0] if (w := self.inverted(int(i))) is not None)
        found = self._first_new_lazily(directions)
        if found is not None:
            return found
        return self.vertex_search(w_min) if fallback else None

    def rule_search(self, p_min: PlanResult, limit: int = 8) -> Candidate | None:
        """pi_ruleSearch: one rule soft at a time, every other as strong as the answers allow.

        For each penalty ``i`` the fastest candidate ``p_min`` breaks and no answer about this task
        has isolated yet: ``argmin (d w_i / S_i - sum_{j != i} s_j w_j / S_j)`` over F, ``s_j`` +1
        for a penalty and -1 for a reward, ``S_j = max(|l_j|, |u_j|, 1)``: rule ``i`` as cheap and
        everything else as strong as F permits. The path for that weight breaks rule ``i`` alone
        when breaking it saves time, so the operator's answer bounds ``w_i`` by itself (a lower
        bound when they keep the rule, an upper one when they accept breaking it), where a path
        breaking ten rules at once bounds only their sum. The first new path is the candidate.
        """
        cfg = self.state.config
        done = isolated_rules(self.state, self.task_index)
        signs = np.where(cfg.upper > 0, 1.0, -1.0)
        rules = [int(i) for i in np.nonzero(p_min.phi > 0)[0] if cfg.upper[i] > 0 and int(i) not in done][:limit]

        def weights() -> Iterator[FloatArray]:  # one LP per rule, solved only when its turn comes
            for i in rules:
                c = -signs / self.lp.scale
                c[i] = cfg.dim / self.lp.scale[i]
                r = self.lp.solve(c, self.feasible.a, self.feasible.b)
                if isinstance(r, LpOptimal):
                    yield r.w

        return self._first_new_lazily(weights())

    def vertex_search(self, start: FloatArray | None = None) -> Candidate | None:
        """Algorithm 2 with k = 1: DFS over vertices of F from the best weight, ``i_max`` at most.

        Vertices are planned ``BATCH`` at a time; the search stops at its plan budget or time
        budget (``seconds``, None: none) and then finds nothing for this task, which passes its turn.
        """
        cfg = self.state.config
        g, h = stack(cfg.lower, cfg.upper, self.feasible.a, self.feasible.b)
        origin = self.state.best[self.task_index].weights if start is None else start
        if bool((g @ origin > h + 1e-6 * max(1.0, float(np.abs(h).max()))).any()):  # best weight cut off by answers
            r = self.lp.solve(np.ones(cfg.dim), self.feasible.a, self.feasible.b)
            if not isinstance(r, LpOptimal):
                return None
            origin = r.w
        scale = np.maximum(np.maximum(np.abs(cfg.lower), np.abs(cfg.upper)), 1.0)

        def key(v: FloatArray) -> tuple[float, ...]:
            return tuple(np.round(v / scale, 9).tolist())

        first = to_vertex(g, h, origin)
        open_list = [(first, vertex_basis(g, h, first))]
        queued: set[tuple[float, ...]] = {key(first)}
        discovered: set[tuple[float, ...]] = set()
        started, visited = time.monotonic(), 0
        while open_list and visited < self.i_max:
            if self.plans >= self.plan_budget or (
                self.seconds is not None and time.monotonic() - started > self.seconds
            ):
                return None  # out of budget: this task passes its turn
            batch: list[tuple[FloatArray, list[int]]] = []
            while open_list and len(batch) < BATCH and visited + len(batch) < self.i_max:
                v, basis = open_list.pop()
                if key(v) not in discovered:
                    discovered.add(key(v))
                    batch.append((v, basis))
            if not batch:
                continue
            visited += len(batch)
            found = self._first_new([v for v, _ in batch])  # one batch: planned in parallel on the pool
            if found is not None:
                return found
            for v, basis in batch:
                for n, nb in adjacent_vertices(g, h, v, basis):
                    if key(n) not in queued:
                        queued.add(key(n))
                        open_list.append((n, nb))
        return None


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
        return f"it contradicts the answer{'s' if many else ''} to quer{'ies' if many else 'y'} {listed}"

    def summary(self, state: SessionState, *, detail: bool = False) -> dict[str, object]:
        """Conflicts (5.5.3); with ``detail`` each weight's interval over F (2d LPs)."""
        lp = self.lp(state)
        feasible = consistent_rows(lp, state)
        out: dict[str, object] = {"conflicts": list(feasible.dropped)}
        if detail:
            out["intervals"] = answer_intervals(state, lp).tolist()
        return out
