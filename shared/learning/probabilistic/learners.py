"""The probabilistic strategies behind one interface: answers in, queries and estimates out.

=====================  ==================================  =================  =====================
strategy               query                               keeps current      estimate
=====================  ==================================  =================  =====================
``merr``               eq. 6.10 (greedy region removal)    yes (Alg. 5)       MAP region (Alg. 5)
``regret``             eq. 7.13 over pre-sampled weights   no (Alg. 6)        posterior mean (Alg. 6)
``regret-incremental`` eq. 10.1, pool grown l per query    yes (10.3)         posterior mean
``mvr``                max volume removal (Sadigh 2017)    yes (thesis 6.3)   posterior mean
``entropy``            max information gain (Biyik 2019)   no (thesis 7.4)    posterior mean
``random``             a uniformly random pair             no                 posterior mean
=====================  ==================================  =================  =====================

MERR, regret and random assume a user of constant accuracy ``p_hat`` (eqs. 6.2, 7.6); MVR and
entropy assume the logistic model with scale ``beta_hat`` and sample their posterior by
Metropolis-Hastings. ``keep_current=True`` forces every strategy to keep the current path (the
fleet does: the robot drives it while the operator answers).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic import baselines, merr, regret
from shared.learning.probabilistic.candidates import Pool, sample_box
from shared.learning.probabilistic.posterior import (
    accuracy_loglik,
    check_accuracy,
    logistic_loglik,
    metropolis,
    normalized,
)

FloatArray = npt.NDArray[np.float64]
STRATEGIES = ("merr", "regret", "regret-incremental", "mvr", "entropy", "random")
KEEPS_CURRENT = {"merr": True, "regret": False, "regret-incremental": True, "mvr": True, "entropy": False}


@dataclass(frozen=True)
class LearnerConfig:
    strategy: str
    p_hat: float = 0.85
    beta_hat: float = 1.0
    posterior_samples: int = 100
    mh_steps: int = 60
    per_iteration: int = 8  # l of thesis 10.3: new weights planned per query (regret-incremental)
    keep_current: bool | None = None

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise InvalidInput("strategy", "one of " + ", ".join(STRATEGIES), self.strategy)
        check_accuracy(self.p_hat)
        if not self.beta_hat > 0:
            raise InvalidInput("beta_hat", "a positive scale", self.beta_hat)
        if self.posterior_samples < 2 or self.per_iteration < 1:
            raise InvalidInput("posterior_samples", "at least 2 samples and 1 new weight per query")

    @property
    def keeps_current(self) -> bool:
        return KEEPS_CURRENT.get(self.strategy, False) if self.keep_current is None else self.keep_current


class Learner:
    """One simulated or live learning run: answers are rows ``h = phi(preferred) - phi(other)``."""

    def __init__(self, config: LearnerConfig, rng: np.random.Generator) -> None:
        self.config, self.rng = config, rng
        self.h = np.zeros((0, 0))
        self._chains: FloatArray | None = None
        self._chains_at = -1

    @property
    def answers(self) -> int:
        return int(self.h.shape[0])

    def observe(self, preferred: FloatArray, other: FloatArray) -> None:
        row = np.asarray(preferred, dtype=np.float64) - np.asarray(other, dtype=np.float64)
        self.h = row[None, :] if self.h.size == 0 else np.vstack([self.h, row])

    def _h(self, dim: int) -> FloatArray:
        return self.h if self.h.size else np.zeros((0, dim))

    # -- posteriors ------------------------------------------------------------------------
    def pool_posterior(self, pool: Pool) -> FloatArray:
        """Posterior over the pool's weights under the constant-accuracy model (eq. 7.11)."""
        return normalized(accuracy_loglik(self._h(pool.dim), pool.weights, self.config.p_hat))

    def samples(self, pool: Pool) -> FloatArray:
        """Posterior samples under the logistic model (one per chain), updated once per answer."""
        cfg = self.config
        if self._chains is None:
            self._chains = sample_box(pool.lower, pool.upper, cfg.posterior_samples, self.rng)
            self._chains_at = -1
        if self._chains_at != self.answers:
            h = self._h(pool.dim)
            steps = cfg.mh_steps * (3 if self._chains_at < 0 else 1)
            self._chains = metropolis(
                lambda w: logistic_loglik(h, w, cfg.beta_hat),
                pool.lower,
                pool.upper,
                self._chains,
                self.rng,
                steps=steps,
            )
            self._chains_at = self.answers
        return self._chains

    def forget_samples(self) -> None:
        """Drop the chains: the next :meth:`samples` starts again from prior draws."""
        self._chains, self._chains_at = None, -1

    def region_posterior(self, pool: Pool) -> FloatArray:
        return merr.region_posterior(pool, self._h(pool.dim), self.config.p_hat)

    # -- queries -----------------------------------------------------------------------------
    def query(self, pool: Pool, current: int, w_current: FloatArray) -> tuple[int, int] | None:
        """The next pair of candidate indices (first = the current path when it is kept)."""
        cfg = self.config
        keep = cfg.keeps_current
        if cfg.strategy == "merr":
            j = merr.greedy_new_path(pool, self.region_posterior(pool), current, cfg.p_hat)
            return None if j is None else (current, j)
        if cfg.strategy in ("regret", "regret-incremental"):
            post = self.pool_posterior(pool)
            if keep:
                n = regret.max_regret_against(pool, post, current, w_current, 1.0)
                return None if n is None else (current, int(pool.opt[n]))
            pair = regret.max_regret_pair(pool, post)
            return None if pair is None else (int(pool.opt[pair[0]]), int(pool.opt[pair[1]]))
        if cfg.strategy == "random":
            others = np.delete(np.arange(pool.n), current)
            if keep:
                return (current, int(self.rng.choice(others))) if others.size else None
            i, j = self.rng.choice(pool.n, size=2, replace=False)
            return int(i), int(j)
        pairs = baselines.pairs_with(current, pool.n) if keep else baselines.all_pairs(pool.n)
        if not len(pairs):
            return None
        score_of = baselines.volume_removal if cfg.strategy == "mvr" else baselines.information_gain
        scores = score_of(self.samples(pool), pool.features, pairs, cfg.beta_hat)
        best = pairs[int(np.argmax(scores))]
        return int(best[0]), int(best[1])

    def proposal(self, pool: Pool, count: int) -> FloatArray:
        """``count`` informative new weights (thesis 10.3): posterior draws of the pool, jittered.

        Half are resampled from the pool's weights by posterior and moved by a Gaussian step of
        a tenth of the box; the other half are uniform prior draws, so regions no answer has
        pointed at yet still get found.
        """
        post = self.pool_posterior(pool)
        k = count // 2
        picks = pool.weights[self.rng.choice(pool.weights.shape[0], size=k, p=post)]
        span = pool.upper - pool.lower
        moved = np.clip(picks + 0.1 * span * self.rng.standard_normal(picks.shape), pool.lower, pool.upper)
        return np.vstack([moved, sample_box(pool.lower, pool.upper, count - k, self.rng)])

    # -- estimates ---------------------------------------------------------------------------
    def estimate(self, pool: Pool) -> tuple[FloatArray, int]:
        """The learned weight and the candidate optimal for it."""
        cfg = self.config
        if cfg.strategy == "merr":
            r = int(np.argmax(self.region_posterior(pool)))
            return merr.region_weight(pool, r), r
        if cfg.strategy in ("mvr", "entropy"):
            w = self.samples(pool).mean(axis=0)
        else:
            w = self.pool_posterior(pool) @ pool.weights
        return w, pool.optimal(w)

    def summary(self, pool: Pool, top: int = 5) -> dict[str, object]:
        """Posterior mean and spread per weight, and for MERR the most likely regions."""
        if self.config.strategy in ("mvr", "entropy"):
            s = self.samples(pool)
            mean, std = s.mean(axis=0), s.std(axis=0)
        else:
            post = self.pool_posterior(pool)
            mean = post @ pool.weights
            std = np.sqrt(np.maximum(post @ (pool.weights - mean) ** 2, 0.0))
        out: dict[str, object] = {"mean": mean.tolist(), "std": std.tolist()}
        if self.config.strategy == "merr":
            rp = self.region_posterior(pool)
            order = np.argsort(-rp)[:top]
            out["regions"] = [{"candidate": int(i), "posterior": float(rp[i])} for i in order if rp[i] > 0]
        return out
