"""Simulated probabilistic learning sessions (thesis chapters 6, 7 and 10.3), one task each.

Paths come from an *oracle*: the optimal candidate of a finite file set, or the planner on a
graph. Per iteration a session records, through the checked metrics of
:mod:`shared.planning.metrics`, the weight error (eq. 7.3) and alignment ``m`` of the estimate,
the path error of its path (eq. 7.4 in the session's error form), its relative reward (the
peers'), the posterior of the user's own region (chapter 6), the probability that the user
answers the query correctly (7.4.2) and the shortest-path calls spent on queries so far.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic.candidates import TOLERANCE, CandidateFile, Pool, distinct, within
from shared.learning.probabilistic.learners import Learner, LearnerConfig
from shared.learning.probabilistic.merr import region_weight
from shared.learning.probabilistic.priors import Prior
from shared.learning.probabilistic.users import SimulatedUser
from shared.planning import InProcessPlanner
from shared.planning.accuracy import alignment, relative_error, relative_reward, weight_error
from shared.planning.task import Task

FloatArray = npt.NDArray[np.float64]


class Oracle(Protocol):
    prior: Prior
    tolerance: float
    calls: int
    initial: FloatArray | None  # the first current weight; None: the prior's start (Algorithm 5, line 1)

    def optimal(self, weights: FloatArray) -> FloatArray:
        """Feature rows of the optimal paths for weight rows (k x D) -> (k x D)."""
        ...

    @property
    def candidates(self) -> FloatArray | None:
        """Every candidate when the set is finite (the relative reward's range), else None."""
        ...


class FileOracle:
    """The optimal candidate of a file's set (a look-up table, as thesis 7.4 uses pre-sampled paths)."""

    def __init__(self, source: CandidateFile) -> None:
        self.source, self.prior, self.tolerance, self.calls = source, source.prior, source.tolerance, 0
        self.initial: FloatArray | None = None

    def optimal(self, weights: FloatArray) -> FloatArray:
        self.calls += weights.shape[0]
        return np.asarray(self.source.features[np.argmin(weights @ self.source.features.T, axis=1)], dtype=np.float64)

    @property
    def candidates(self) -> FloatArray | None:
        return self.source.features


class PlannerOracle:
    """Shortest paths of one task: features ``[phi, t]`` for weights ``[w, w_time]`` (eq. 7.1 = eq. 4.3 x w_time)."""

    def __init__(
        self,
        planner: InProcessPlanner,
        task: Task,
        lower: FloatArray,
        upper: FloatArray,
        initial: FloatArray | None = None,
    ) -> None:
        self.planner, self.task, self.calls = planner, task, 0
        self.prior, self.tolerance, self.initial = Prior.box(lower, upper), TOLERANCE, initial

    def optimal(self, weights: FloatArray) -> FloatArray:
        self.calls += weights.shape[0]
        scaled = weights[:, :-1] / weights[:, -1:]  # the optimum of t + phi . w / w_t is scale-free
        rows = [r for [r] in self.planner.plan_batch([self.task], scaled)]
        return np.array([[*r.phi, r.travel_time] for r in rows])

    @property
    def candidates(self) -> FloatArray | None:
        return None


def presampled_pool(oracle: Oracle, samples: int, rng: np.random.Generator) -> Pool:
    """Thesis Algorithm 5/6, line 2: sample prior weights, plan them, keep the non-equivalent paths."""
    w = oracle.prior.sample(samples, rng)
    return _pool_from(oracle.optimal(w), w, oracle)


def _pool_from(features: FloatArray, weights: FloatArray, oracle: Oracle) -> Pool:
    f = features[distinct(features, oracle.tolerance)]
    if f.shape[0] < 2:  # one path for every weight: a second, equivalent row only so the pool exists (no query)
        f = np.vstack([f, f[0] * 1.0001])
    return Pool.over(f, weights, oracle.prior, oracle.tolerance)


@dataclass
class SessionRecord:
    strategy: str
    weight_error: list[float] = field(default_factory=list)  # per iteration 1..K
    alignment: list[float] = field(default_factory=list)
    path_error: list[float] = field(default_factory=list)  # in the session's error form
    relative_reward: list[float] = field(default_factory=list)
    user_region_posterior: list[float] = field(default_factory=list)
    p_correct: list[float] = field(default_factory=list)
    calls: list[int] = field(default_factory=list)  # shortest-path calls spent on queries so far


def user_region_posterior(learner: Learner, pool: Pool, user_row: FloatArray) -> float:
    """``P(w_user in Omega_user | U)``: MERR's region posterior, else the posterior mass optimal for that path."""
    try:
        j = pool.index_of(user_row)
    except InvalidInput:
        return 0.0
    if learner.config.strategy == "merr":
        return float(learner.region_posterior(pool)[j])
    if learner.config.sampled:
        s = learner.samples(pool)
        return float(np.mean(np.argmin(s @ pool.features.T, axis=1) == j))
    return float(learner.pool_posterior(pool)[pool.opt == j].sum())


def simulate(
    config: LearnerConfig,
    oracle: Oracle,
    user: SimulatedUser,
    *,
    iterations: int,
    rng: np.random.Generator,
    pool: Pool | None = None,
    presample: int = 200,
    error_form: str = "ratio",
) -> SessionRecord:
    """One session of ``iterations`` queries; ``pool`` (pre-sampled, shared across trials) or built here.

    The first current path is the one for the oracle's ``initial`` weight, else for the upper
    weight bound of a box prior (Algorithm 5, line 1: every rule obeyed) or a prior draw on the
    ball or sphere. A pool given with an ``initial`` weight should hold that path already (it is
    added, without a weight, when it does not); otherwise the path and its weight are added.
    ``regret-incremental``
    starts from it and ``per_iteration`` prior draws and grows by ``per_iteration`` informative
    weights per query (thesis 10.3). The user's weight must lie in the prior.
    """
    oracle.prior.check(user.weights[None, :], "user")
    learner = Learner(config, rng)
    incremental = config.strategy == "regret-incremental"
    calls0 = oracle.calls
    w_cur = oracle.prior.start(rng) if oracle.initial is None else oracle.initial.copy()
    f_cur = oracle.optimal(w_cur[None, :])[0]
    if incremental:
        w = np.vstack([w_cur, oracle.prior.sample(config.per_iteration, rng)])
        pool = _pool_from(oracle.optimal(w), w, oracle)
    elif pool is None:
        pool = presampled_pool(oracle, presample, rng)
    if oracle.initial is None or incremental:
        pool = pool.extended(f_cur[None, :], w_cur[None, :])
    elif not within(pool.features, f_cur, pool.scale, pool.tolerance).any():
        pool = pool.extended(f_cur[None, :])  # a shared pool stays the same object: its LP regions are cached
    user_calls = oracle.calls
    user_row = oracle.optimal(user.weights[None, :])[0]
    oracle.calls = user_calls  # the user's own optimum is evaluation, not learning
    rec = SessionRecord(config.strategy)
    for _ in range(iterations):
        if incremental:
            new = learner.proposal(pool, config.per_iteration)
            pool = pool.extended(oracle.optimal(new), new)
        current = pool.index_of(f_cur)
        pair = learner.query(pool, current, w_cur)
        if pair is not None:
            i, j = pair
            fi, fj = pool.features[i], pool.features[j]
            rec.p_correct.append(user.prob_correct(fi, fj))
            first = user.prefers_first(fi, fj, rng)
            learner.observe(fi, fj) if first else learner.observe(fj, fi)
            if config.keeps_current and not first:
                f_cur, w_cur = fj, region_weight(pool, j)
        else:
            rec.p_correct.append(float("nan"))
        rec.calls.append(oracle.calls - calls0)
        w_est, idx = learner.estimate(pool)
        marker = oracle.calls
        f_est = pool.features[idx] if config.strategy == "merr" else oracle.optimal(w_est[None, :])[0]
        oracle.calls = marker  # evaluating the estimate is not a learning call either
        record(
            rec, learner, pool, oracle=oracle, user=user, user_row=user_row, f_est=f_est, w_est=w_est, form=error_form
        )
    return rec


def record(
    rec: SessionRecord,
    learner: Learner,
    pool: Pool,
    *,
    oracle: Oracle,
    user: SimulatedUser,
    user_row: FloatArray,
    f_est: FloatArray,
    w_est: FloatArray,
    form: str,
) -> None:
    """One iteration's metrics, each from the checked implementation (a refusal names candidate and weight).

    The relative reward's range is the oracle's finite set, or the pool's candidates with the
    estimate's and the user's paths when the oracle is a planner.
    """
    label = np.round(user.weights, 4).tolist()
    rec.path_error.append(
        float(relative_error(user.cost(f_est), user.cost(user_row), form, candidate="of the estimate", weight=label))
    )
    found = oracle.candidates
    cands = np.vstack([pool.features, f_est, user_row]) if found is None else found
    chosen = int(np.argmin(np.abs(cands - f_est).sum(axis=1)))
    rec.relative_reward.append(relative_reward(cands, chosen, user.weights))
    rec.weight_error.append(weight_error(w_est, user.weights))
    rec.alignment.append(alignment(w_est, user.weights))
    rec.user_region_posterior.append(user_region_posterior(learner, pool, user_row))
