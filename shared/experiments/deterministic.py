"""Thesis chapters 4-5 experiments with deterministic simulated operators.

A *trial* is one task on a graph, a subset of ``n`` penalty constraints, hidden weights
``w_user`` and a policy. As in thesis 4.3 the bounds are Lemma 2's ``w_max = t(P_inf)`` and
``P0`` obeys every rule. Per iteration the trial records the relative error (eq. 4.8) of the
best path and of the presented path, shortest-path calls and the time to find the new weight.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from shared.learning import defaults
from shared.learning import session as ls
from shared.learning.deterministic import Deterministic, consistent_rows
from shared.learning.feasible import LpOptimal
from shared.learning.operators import USER_TYPES, DeterministicOperator
from shared.planning import InProcessPlanner
from shared.planning.metrics import entropy_ratio, global_time_ratio, task_time_ratio
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult, Task
from shared.rules.features import FeatureMatrix

FloatArray = npt.NDArray[np.float64]


def sub_features(f: FeatureMatrix, cols: npt.NDArray[np.int64], upper: float) -> FeatureMatrix:
    """Only constraints ``cols``, with bounds ``[0, upper]`` (chapter 4's penalties)."""
    return FeatureMatrix(
        f.phi[:, cols].tocsr(),
        tuple(f.constraints[i] for i in cols),
        np.zeros(cols.size),
        np.full(cols.size, upper),
        f.mode,
    )


@dataclass
class Trial:
    policy: str
    n: int
    errors_best: list[float] = field(default_factory=list)  # per iteration j = 1..J
    errors_shown: list[float] = field(default_factory=list)
    costs_best: list[float] = field(default_factory=list)
    plans: int = 0
    seconds_per_weight: list[float] = field(default_factory=list)
    converged_at: int | None = None  # the number of queries after which no new weight was found
    improvement: float = 0.0  # Delta C of thesis Table 4.3: (c(P0) - c(P_best)) / c(P0), in percent

    def iterations_to(self, tol: float) -> int:
        """First iteration with a best path within ``tol`` of the optimum (0: P0 already was)."""
        for j, e in enumerate([self.error0, *self.errors_best]):
            if e <= tol:
                return j
        return len(self.errors_best)

    error0: float = 0.0


def run_trial(
    planner: InProcessPlanner,
    task: Task,
    cols: npt.NDArray[np.int64],
    make_weights: Callable[[float], FloatArray],
    *,
    policy: str,
    iterations: int = 30,
) -> Trial:
    """One single-task session; ``make_weights(w_max)`` draws the hidden weights."""
    base = planner.features
    probe = InProcessPlanner(planner.graph, sub_features(base, cols, 1.0))
    w_max = probe.plan(task, np.full(cols.size, np.inf)).travel_time  # Lemma 2
    features = sub_features(base, cols, w_max)
    local = InProcessPlanner(planner.graph, features)
    w_user = make_weights(w_max)
    w0 = np.full(cols.size, w_max)
    p0 = local.plan(task, w0)
    optimum = local.plan(task, w_user)
    c_opt = optimum.cost

    def cost(r: object) -> float:
        return float(r.travel_time + r.phi @ w_user)  # type: ignore[attr-defined]

    cfg = ls.SessionConfig(
        "x", "spec", 1, "h", (task,), {}, f"deterministic:{policy}", iterations, 0, features.lower, features.upper, 1e-6
    )
    state = ls.start(cfg, (ls.Candidate(w0, p0),))
    strategy = Deterministic(policy, subset=1, plan_budget=10**9, seconds=None)  # Algorithm 2 bounded by i_max only
    operator = DeterministicOperator(w_user)
    trial = Trial(policy, int(cols.size), error0=cost(p0) / c_opt - 1)
    for _ in range(iterations):
        t0 = time.perf_counter()
        q = strategy.propose(state, local)
        trial.seconds_per_weight.append(time.perf_counter() - t0)
        if q is None:
            trial.converged_at = state.answers
            break
        state = ls.answer(ls.pose_query(state, q), q.iteration, operator.answer(q))
        trial.errors_shown.append(cost(q.b.result) / c_opt - 1)
        trial.errors_best.append(cost(state.best[0].result) / c_opt - 1)
        trial.costs_best.append(cost(state.best[0].result))
    trial.plans = strategy.plans + 3
    final = cost(state.best[0].result)
    trial.improvement = 100.0 * (cost(p0) - final) / cost(p0)
    return trial


def carried(values: list[float], length: int, last: float) -> list[float]:
    """Values per iteration, the last one carried forward after convergence."""
    return [*values, *([values[-1] if values else last] * (length - len(values)))][:length]


@dataclass
class Simulated:
    """A finished multi-task session and the seconds from each answer to the next query."""

    state: ls.SessionState
    strategy: Deterministic
    latencies: list[float]
    initial: tuple[PlanResult, ...]  # P0 of every task


def simulate_session(
    planner: Planner,
    features: FeatureMatrix,
    tasks: list[Task],
    w_user: FloatArray,
    *,
    budget: int,
    seed: int,
    subset: int = defaults.SUBSET,
    eps: float = 1e-6,
) -> Simulated:
    """pi_minSearch with Algorithm 4 against a deterministic operator until converged or ``budget`` answers."""
    cfg = ls.SessionConfig(
        "sim",
        "spec",
        1,
        "h",
        tuple(tasks),
        {},
        "deterministic:minSearch",
        budget,
        seed,
        features.lower,
        features.upper,
        eps,
        subset=subset,
    )
    w0 = features.initial_weights()
    [p0] = planner.plan_batch(tasks, w0[None, :])
    state = ls.start(cfg, tuple(ls.Candidate(w0, r) for r in p0))
    strategy = Deterministic("minSearch", subset=subset, plan_budget=10**9, seconds=None)
    operator = DeterministicOperator(w_user)
    latencies: list[float] = []
    q = strategy.propose(state, planner)
    while q is not None:
        state = ls.pose_query(state, q)
        started = time.perf_counter()
        state = ls.answer(state, q.iteration, operator.answer(q))
        q = None if state.done else strategy.propose(state, planner)
        latencies.append(time.perf_counter() - started)
    return Simulated(state, strategy, latencies, tuple(p0))


def study_user(kind: str, features: FeatureMatrix, scale: float, rng: np.random.Generator) -> FloatArray:
    """A simulated study participant of Table 4.1's ``kind``: every rule weighed by a fraction of its range.

    For fractions ``f_i ~ U(lo, hi)`` of the kind (:data:`~shared.learning.operators.USER_TYPES`):
    a penalty weighs ``f_i * scale`` seconds per violating edge (``scale`` the session's Lemma 2
    bound, the mean ``t(P_inf)`` of its tasks), a road's reward ``f_i * l_i`` (``l_i < 0`` the
    strongest reward, thesis 5.2.2): a high-trust user keeps every rule and drives the roads, a
    low-trust user gives little for any of them.
    """
    _, (lo, hi) = USER_TYPES[kind]
    f = rng.uniform(lo, hi, features.dim)
    return np.asarray(np.where(features.signs > 0, f * scale, f * features.lower), dtype=np.float64)


def thesis_final_weights(strategy: Deterministic, state: ls.SessionState) -> FloatArray:
    """``w_final = argmax 1 . w`` over the feasible set (thesis 5.3.2; contradicting answers dropped, 5.5.3).

    Rewards go to 0 unless an answer holds them, penalties to the highest weight the answers allow.
    """
    lp = strategy.lp(state)
    feasible = consistent_rows(lp, state)
    r = lp.solve(-np.ones(state.config.dim), feasible.a, feasible.b)
    return r.w if isinstance(r, LpOptimal) else state.estimate()


@dataclass
class MultiTaskResult:
    iterations: int
    task_time_ratio: tuple[float, float]  # initial (w0), final (thesis w_final)
    global_time_ratio: tuple[float, float]
    entropy_ratio: tuple[float, float]
    improvement: float  # mean over tasks of (c(P0) - c(P_best)) / c(P0) under w_user, percent
    task_time_ratio_kept: float  # final, with the sessions' estimate (rewards kept as strong as answers allow)
    accepted: float  # alpha_all of thesis 5.4.3: share of answers preferring the new path
    accepted_tasks: float  # alpha_tasks: share of the tasks asked about where some new path was preferred


def run_multi_task(
    planner: InProcessPlanner,
    tasks: list[Task],
    w_user: FloatArray,
    *,
    iterations: int,
    rng: np.random.Generator,
    subset: int = defaults.SUBSET,
) -> MultiTaskResult:
    """Chapter 5: one feasible set for all tasks (Algorithm 4), all constraints, ``iterations`` answers.

    Time and entropy ratios (5.2.4) of the initial specification ``w0`` and of the revised one
    ``w_final`` (:func:`thesis_final_weights`).
    """
    f = planner.features
    sim = simulate_session(planner, f, tasks, w_user, budget=iterations, seed=int(rng.integers(1 << 30)), subset=subset)
    state, strategy, p0 = sim.state, sim.strategy, sim.initial
    w0 = f.initial_weights()
    w_final = thesis_final_weights(strategy, state)

    def c(r: object) -> float:
        return float(r.travel_time + r.phi @ w_user)  # type: ignore[attr-defined]

    gain = float(np.mean([100 * (c(a) - c(b.result)) / c(a) for a, b in zip(p0, state.best, strict=True)]))
    asked = [(t, choice) for _, t, _, _, choice in state.evidence()]
    won = {t for t, choice in asked if choice == "b"}
    seed = int(rng.integers(1 << 30))
    return MultiTaskResult(
        state.answers,
        (task_time_ratio(planner, tasks, w0), task_time_ratio(planner, tasks, w_final)),
        (
            global_time_ratio(planner, w0, rng=np.random.default_rng(seed), sources=12),
            global_time_ratio(planner, w_final, rng=np.random.default_rng(seed), sources=12),
        ),
        (entropy_ratio(planner, w0), entropy_ratio(planner, w_final)),
        gain,
        task_time_ratio(planner, tasks, strategy.final_weights(state)),
        float(np.mean([choice == "b" for _, choice in asked])) if asked else 0.0,
        len(won) / max(len({t for t, _ in asked}), 1),
    )
