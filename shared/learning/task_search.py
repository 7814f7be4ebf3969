"""The per-task searches of the deterministic strategy (thesis chapter 4, Algorithms 2-3).

* **pi_minSearch** (Algorithm 3): ``w = argmin 1 . w`` over F; if its path was seen already, for
  every constraint the path uses invert that constraint's search direction (``c_i = -1``) and
  solve again; if all of those were seen too, fall back to pi_vertexSearch.
* **pi_vertexSearch** (Algorithm 2): depth-first search over the vertices of F, from the current
  best weight, through adjacent vertices, at most ``i_max`` vertices.
* **pi_ruleSearch**: one rule soft at a time, every other as strong as the answers allow.

"Seen" is equivalence (Definition 3): same travel time and violation vector as a path already
shown for that task. :class:`TaskSearch` runs them for one task; the strategy that chooses among
the tasks is :class:`~shared.learning.deterministic.Deterministic`.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from shared.learning import defaults
from shared.learning.consistent import Effective
from shared.learning.feasible import FeasibleSetLP, LpOptimal
from shared.learning.polytope import adjacent_vertices, stack, to_vertex, vertex_basis
from shared.learning.session import Candidate, SessionState
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult

FloatArray = npt.NDArray[np.float64]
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
