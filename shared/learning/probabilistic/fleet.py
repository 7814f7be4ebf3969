"""The probabilistic strategies in a multi-task learning session on the lattice.

Features are ``[phi, t]`` and weights ``[w, 1]`` (cost = eq. 4.3). Each task has its own pool:
weights drawn for that task and planned (``regret-incremental``: ``per_iteration`` weights at
first, then ``per_iteration`` informative ones per query, thesis 10.3), plus every path shown.
The prior box is the session's bounds with each penalty capped where it outweighs every detour
of the session (:func:`~shared.learning.session.prior_upper`). The draws are scaled to the site:
penalties log-uniform over three decades below the cap (a uniform draw would put nearly every
penalty far above what breaking a rule saves, so no candidate would break one), rewards uniform,
and for every rule on the task's corridor (broken by its fastest path) one weight that makes
that rule alone soft, so that each such rule appears in some candidate. The sampled posteriors
(MVR, information gain) draw under the same distribution (the ``site`` prior of
:mod:`.priors`): uniform on ``[0, cap]`` a penalty would almost surely exceed what breaking its
rule saves, every pair breaking a rule would look foregone, and those strategies would ask only
about lanes. All pools are built
when the session starts. Every answer, on any task, is one observation
for the shared weights; "about the same" teaches these models nothing. Tasks take turns; the
query always keeps the task's current best path (the robot drives it meanwhile), and the
estimate is each strategy's own (for MERR over several tasks: the prior weight maximizing the
product of the tasks' region posteriors).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from shared.learning import defaults, registry
from shared.learning.probabilistic.candidates import Pool, feature_keys
from shared.learning.probabilistic.learners import STRATEGIES, Learner, LearnerConfig
from shared.learning.probabilistic.merr import region_weight
from shared.learning.probabilistic.priors import Prior
from shared.learning.session import Candidate, Query, SessionState, prior_upper
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult

FloatArray = npt.NDArray[np.float64]
FLEET_STRATEGIES = tuple(n for n in STRATEGIES if n in registry.NAMES and n != "random")
"""The probabilistic learners a session can use (a session's ``random`` is :class:`RandomFeasible`
of :mod:`shared.learning.strategies`, not the learners' baseline of that name)."""


def row(r: PlanResult) -> FloatArray:
    return np.array([*r.phi, r.travel_time])


def observe_corrections(learner: Learner, state: SessionState, answers: int | None = None) -> None:
    """A correction ``Q`` of the shown paths ``P^i`` is one observation "``Q`` over ``P^i``" per path:
    the likelihood terms ``p^QA`` and ``p^QB`` of 10.2. A correction no prior weight explains
    (``explained`` false) waits for a modification of the specification, as in the feasible set."""
    last = state.answers if answers is None else answers
    for c in state.corrections:
        if c.iteration <= last and c.explained:
            for s in c.shown:
                learner.observe(row(c.q.result), row(s.result))


def site_draws(lower: FloatArray, upper: FloatArray, n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` weights of the site prior on the box (:meth:`.priors.Prior.site`): penalties
    (``lower >= 0``) log-uniform over ``[upper 10^-DECADES, upper]``, rewards uniform in
    ``[lower, upper]``; a fixed coordinate (``lower == upper``, the time weight) stays fixed."""
    return Prior.site(lower, upper).sample(n, rng)


def corridor_draws(state: SessionState, task: int, fastest: PlanResult, upper: FloatArray) -> FloatArray:
    """One weight per penalty the task's fastest path breaks: every penalty at its cap (rules
    obeyed) and rewards at their bound, but that one penalty at 0 (that rule alone soft)."""
    cfg = state.config
    w0 = np.where(cfg.upper > 0, upper[:-1], cfg.lower)
    broken = [i for i in np.nonzero(fastest.phi > 0)[0] if cfg.upper[i] > 0]
    rows = []
    for i in broken:
        w = w0.copy()
        w[i] = 0.0
        rows.append(np.append(w, 1.0))
    return np.array(rows).reshape(-1, cfg.dim + 1)


@dataclass
class TaskPool:
    """One task's candidates (by equivalence class) and the weights planned or shown for it."""

    lower: FloatArray
    upper: FloatArray
    paths: dict[bytes, Candidate] = field(default_factory=dict)  # feature key -> a weight and its path
    weights: list[FloatArray] = field(default_factory=list)
    grown_to: int = 0  # the last iteration whose informative weights were added
    pool: Pool | None = None
    _held: set[tuple[bytes, bytes]] = field(default_factory=set)  # (path, weight) pairs already in the pool

    def add(self, cands: list[Candidate]) -> None:
        """Add paths and their weights; a (path, weight) pair already held is not counted twice."""
        rows = [row(c.result) for c in cands]
        for key, c in zip(feature_keys(np.array(rows)), cands, strict=True):
            mark = (key, np.asarray(c.weights, dtype=np.float64).tobytes())
            if mark in self._held:
                continue
            self._held.add(mark)
            self.paths.setdefault(key, c)
            self.weights.append(np.append(c.weights, 1.0))
        if len(self.paths) >= 2 and len(self.weights) > (0 if self.pool is None else self.pool.weights.shape[0]):
            features = np.array([row(c.result) for c in self.paths.values()])
            self.pool = Pool.build(
                features, np.clip(np.array(self.weights), self.lower, self.upper), self.lower, self.upper
            )

    def candidate(self, index: int) -> Candidate:
        assert self.pool is not None
        return self.paths[feature_keys(self.pool.features[index][None, :])[0]]


class FleetProbabilistic:
    """The session strategy (``Strategy`` protocol) of one of :data:`FLEET_STRATEGIES`.

    One object per session: its pools and posterior belong to that session.
    """

    def __init__(
        self,
        name: str,
        *,
        samples: int = defaults.POOL_SAMPLES,
        per_iteration: int = defaults.PER_ITERATION,
        beta_hat: float = defaults.BETA_HAT,
    ) -> None:
        self.name, self.samples, self.per_iteration, self.beta_hat = name, samples, per_iteration, beta_hat
        self.pools: dict[int, TaskPool] = {}
        self.plans = 0
        self._status: tuple[int, Learner] | None = None

    def _config(self, state: SessionState) -> LearnerConfig:
        return LearnerConfig(
            self.name,
            p_hat=state.config.p_hat,
            beta_hat=self.beta_hat,
            per_iteration=self.per_iteration,
            keep_current=True,
        )

    def _box(self, state: SessionState) -> tuple[FloatArray, FloatArray]:
        cfg = state.config
        return np.append(cfg.lower, 1.0), np.append(prior_upper(state), 1.0)

    def _learner(self, state: SessionState, answers: int | None = None) -> Learner:
        cfg = state.config
        learner = Learner(
            self._config(state), np.random.default_rng([cfg.seed, 7, state.answers]), Prior.site(*self._box(state))
        )
        for it, _, a, b, choice in state.evidence():
            if answers is not None and it > answers:
                break
            if choice == "a":
                learner.observe(row(a.result), row(b.result))
            elif choice == "b":
                learner.observe(row(b.result), row(a.result))
        observe_corrections(learner, state, answers)
        return learner

    def _status_learner(self, state: SessionState) -> Learner:
        """One learner for the estimate and the summary of the same answers (its posterior sampled once)."""
        if self._status is None or self._status[0] != state.answers:
            self._status = (state.answers, self._learner(state))
        return self._status[1]

    def _plan(self, planner: Planner, state: SessionState, task: int, weights: FloatArray) -> list[Candidate]:
        results = planner.plan_batch([state.config.tasks[task]], weights[:, :-1])
        self.plans += weights.shape[0]
        return [Candidate(w[:-1], r) for w, [r] in zip(weights, results, strict=True)]

    def task_pool(self, state: SessionState, task: int, planner: Planner, *, grow: bool = True) -> TaskPool:
        """The task's pool with every path shown; ``regret-incremental`` adds ``l`` informative
        weights when ``grow`` and the pool has not grown for this iteration yet (10.3)."""
        cfg = state.config
        lower, upper = self._box(state)
        if task not in self.pools:
            rng = np.random.default_rng([cfg.seed, 1, task])
            n = self.per_iteration if self.name == "regret-incremental" else self.samples
            tp = TaskPool(lower, upper)
            [fastest] = self._plan(planner, state, task, np.append(np.zeros(cfg.dim), 1.0)[None, :])
            draws = np.vstack([corridor_draws(state, task, fastest.result, upper), site_draws(lower, upper, n, rng)])
            tp.add([state.best[task], fastest, *self._plan(planner, state, task, draws)])
            self.pools[task] = tp
        tp = self.pools[task]
        shown = [state.best[task]] + [c for t, c in state.shown if t == task]
        tp.add(shown)
        it = state.answers + 1
        if grow and self.name == "regret-incremental" and tp.grown_to < it and tp.pool is not None:
            learner = self._learner(state)  # its own generator: the status learner's draws stay as they are
            learner.rng = np.random.default_rng([cfg.seed, 2, task, it])
            tp.add(self._plan(planner, state, task, learner.proposal(tp.pool, self.per_iteration)))
            tp.grown_to = it
        return tp

    # -- the Strategy protocol --------------------------------------------------------------
    def propose(self, state: SessionState, planner: Planner) -> Query | None:
        """Tasks take turns; a task whose strategy finds no pair that is new passes its turn on.

        A pair already answered (other than "about the same") is not asked again: the operator
        said what they prefer, and asking twice would spend a query on it (the confirmation of a
        doubtful answer is the session's to ask, not the strategy's).
        """
        cfg = state.config
        iteration = state.answers + 1
        n = len(cfg.tasks)
        for t in range(n):  # every task's pool is built at the first query, so later answers stay quick
            self.task_pool(state, t, planner, grow=False)
        learner = self._status_learner(state)
        for k in range(n):
            task = (iteration - 1 + k) % n
            pool = self.task_pool(state, task, planner)
            asked = {
                frozenset(feature_keys(np.array([row(a.result), row(b.result)])))
                for _, t, a, b, choice in state.evidence()
                if t == task and choice != "same"
            }
            b = self._new_pair(learner, pool, state.best[task], asked)
            if b is not None:
                return Query(iteration, task, state.best[task], b)
        return None

    def _new_pair(
        self, learner: Learner, tp: TaskPool, best: Candidate, asked: set[frozenset[bytes]], tries: int = 8
    ) -> Candidate | None:
        """The strategy's pick for this task; a candidate that would repeat a pair is set aside."""
        pool = tp.pool
        if pool is None:
            return None
        best_key = feature_keys(row(best.result)[None, :])[0]
        for _ in range(tries):
            current = pool.index_of(row(best.result))
            w_cur = np.append(best.weights, 1.0).clip(pool.lower, pool.upper)
            pair = learner.query(pool, current, w_cur)
            if pair is None:
                return None
            key = feature_keys(pool.features[pair[1]][None, :])[0]
            b = tp.paths[key]
            if frozenset((best_key, key)) not in asked and not b.result.equivalent_to(best.result):
                return b
            keep = np.array([i for i in range(pool.n) if i != pair[1]])
            if keep.size < 2:
                return None
            pool = Pool.build(pool.features[keep], pool.weights, pool.lower, pool.upper)
        return None

    def _union(self, state: SessionState) -> Pool | None:
        pools = [tp.pool for tp in self.pools.values() if tp.pool is not None]
        if not pools:
            return None
        first = pools[0]
        return Pool.build(first.features, np.vstack([p.weights for p in pools]), first.lower, first.upper)

    def estimate(self, state: SessionState) -> FloatArray:
        """The learned weights ``[w, 1]`` (see the module docstring)."""
        union = self._union(state)
        if union is None:
            return np.append(state.estimate(), 1.0)
        learner = self._status_learner(state)
        if self.name != "merr":
            return learner.estimate(union)[0]
        score = np.zeros(union.weights.shape[0])
        for tp in self.pools.values():
            if tp.pool is None:
                continue
            post = learner.region_posterior(tp.pool)
            with np.errstate(divide="ignore"):
                score += np.log(post[np.argmin(union.weights @ tp.pool.features.T, axis=1)])
        best = union.weights[score == score.max()]
        return np.asarray(best.mean(axis=0), dtype=np.float64)

    def contradiction(self, state: SessionState, query: Query, choice: str) -> str | None:
        """None: the posterior weighs an answer against the others (eqs. 6.3, 7.6) instead."""
        return None

    def final_weights(self, state: SessionState) -> FloatArray:
        return np.asarray(self.estimate(state)[:-1], dtype=np.float64)

    def summary(self, state: SessionState, *, detail: bool = False) -> dict[str, object]:
        union = self._union(state)
        if union is None:
            return {}
        learner = self._status_learner(state)
        s = learner.summary(union)
        out: dict[str, object] = {
            "posterior": {"mean": list(s["mean"])[:-1], "std": list(s["std"])[:-1]},  # type: ignore[call-overload]
            "observations": learner.answers,
        }
        if self.name == "merr":
            regions = []
            for task, tp in sorted(self.pools.items()):
                if tp.pool is None:
                    continue
                post = learner.region_posterior(tp.pool)
                for i in np.argsort(-post)[:3]:
                    c = tp.candidate(int(i))
                    regions.append(
                        {
                            "task_id": state.config.tasks[task].task_id,
                            "posterior": float(post[i]),
                            "travel_time": c.result.travel_time,
                            "weights": region_weight(tp.pool, int(i))[:-1].tolist(),
                        }
                    )
            out["regions"] = regions
        return out
