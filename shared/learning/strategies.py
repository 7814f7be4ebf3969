"""Query strategies: each proposes the next (task, candidate) pair of a session.

``random`` is the simplest admissible-by-construction strategy: it samples weights from the
session's box (penalties log-uniform below where they stop mattering, as the probabilistic pools
are drawn) intersected with the learned half-spaces (rejection sampling), plans them in one
batch, and shows the first path not equivalent (thesis Definition 3) to the task's best.
Tasks take turns. The deterministic (thesis chapters 4-5) and probabilistic strategies
(chapters 6, 7, 10.3: ``shared/learning/probabilistic``) plug in behind the same
:class:`Strategy` protocol; :mod:`shared.learning.registry` lists them. A strategy object
belongs to one session and keeps that session's learning state.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning import defaults, registry
from shared.learning.corrections.fleet import NAME as CORRECTIONS
from shared.learning.corrections.fleet import FleetCorrections
from shared.learning.deterministic import Deterministic
from shared.learning.probabilistic.fleet import FLEET_STRATEGIES, FleetProbabilistic, site_draws
from shared.learning.session import Candidate, Query, SessionConfig, SessionState, prior_upper
from shared.planning.protocol import Planner

FloatArray = npt.NDArray[np.float64]


class Strategy(Protocol):
    name: str

    def propose(self, state: SessionState, planner: Planner) -> Query | None:
        """The next query, or None when no new non-equivalent path can be found."""
        ...

    def final_weights(self, state: SessionState) -> FloatArray:
        """The weights to accept as the revised specification."""
        ...

    def summary(self, state: SessionState, *, detail: bool = False) -> dict[str, object]:
        """What the strategy knows beyond the estimate (conflicts, posteriors; intervals with ``detail``)."""
        ...

    def contradiction(self, state: SessionState, query: Query, choice: str) -> str | None:
        """Why ``choice`` contradicts the answers so far, if it does (None: it does not, or the
        strategy's model absorbs contradictions, as the probabilistic ones do)."""
        ...


class RandomFeasible:
    """The ``random`` strategy (module docstring): random feasible weights, tasks in turn."""

    name = "random"

    def __init__(self, draws: int = 256, batch: int = 16, rounds: int = 2) -> None:
        self.draws, self.batch, self.rounds = draws, batch, rounds  # rounds: passes over every task

    def propose(self, state: SessionState, planner: Planner) -> Query | None:
        """The next query: the first sampled feasible weight whose path is new for its task.

        Task ``(i - 1 + r) mod n`` is tried in round ``r`` of iteration ``i`` (``n`` tasks,
        ``rounds * n`` tries at most). Each try draws ``draws`` weights of the site prior
        (:func:`~shared.learning.probabilistic.fleet.site_draws`: penalties log-uniform up to
        :func:`~shared.learning.session.prior_upper`, rewards uniform on their bounds), keeps
        those in the learned half-spaces ``A w <= b + 1e-9`` (rejection sampling), plans the
        first ``batch`` of them and returns the first path not equivalent (Definition 3: the same
        time and violation vector) to the task's best. The draws are seeded by the session's seed
        and the iteration.

        Parameters
        ----------
        state : SessionState
            The session so far.
        planner : Planner
            Plans the kept weights of one task in one batch.

        Returns
        -------
        Query or None
            Path ``a`` the task's best, ``b`` the new path; None when no try found one.
        """
        cfg = state.config
        iteration = state.answers + 1
        rng = np.random.default_rng([cfg.seed, iteration])
        n = len(cfg.tasks)
        hi = prior_upper(state)
        for r in range(self.rounds * n):
            task_index = (iteration - 1 + r) % n
            draws = site_draws(cfg.lower, hi, self.draws, rng)
            learned, _ = state.active()
            ok = (
                np.all(draws @ learned.a.T <= learned.b + 1e-9, axis=1) if learned.b.size else np.ones(self.draws, bool)
            )
            feasible = draws[ok][: self.batch]
            if feasible.shape[0] == 0:
                continue
            best = state.best[task_index]
            results = planner.plan_batch([cfg.tasks[task_index]], feasible)
            for w, [res] in zip(feasible, results, strict=True):
                if not res.equivalent_to(best.result):
                    return Query(iteration, task_index, best, Candidate(w, res))
        return None

    def final_weights(self, state: SessionState) -> FloatArray:
        return state.estimate()

    def summary(self, state: SessionState, *, detail: bool = False) -> dict[str, object]:
        return {}

    def contradiction(self, state: SessionState, query: Query, choice: str) -> str | None:
        return None


def make_strategy(config: SessionConfig) -> Strategy:
    """The strategy object of one session (it keeps that session's learning state: the
    feasible-set LP, the candidate pools, the posterior)."""
    name = config.strategy
    if name.startswith("deterministic:"):
        return Deterministic(name.split(":", 1)[1], subset=config.subset, i_max=defaults.I_MAX)
    if name == "random":
        return RandomFeasible()
    if name == CORRECTIONS:
        if config.cost_map is None:
            raise InvalidInput("cost_map", "the cells and primitives of a corrections session")
        return FleetCorrections(config.cost_map, lam=config.lam, eps=defaults.CORRECTION_EPS)
    if name in FLEET_STRATEGIES:
        return FleetProbabilistic(
            name, samples=defaults.POOL_SAMPLES, per_iteration=defaults.PER_ITERATION, beta_hat=defaults.BETA_HAT
        )
    raise InvalidInput("strategy", "one of " + ", ".join(registry.NAMES), name)
