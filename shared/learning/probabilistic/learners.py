"""The probabilistic strategies behind one interface: answers in, queries and estimates out.

=====================  ==================================  =================  =====================
strategy               query                               keeps current      estimate
=====================  ==================================  =================  =====================
``merr``               eq. 6.10 (greedy region removal)    yes (Alg. 5)       MAP region (Alg. 5)
``regret``             eq. 7.13 over pre-sampled weights   no (Alg. 6)        posterior mean (Alg. 6)
``regret-incremental`` eq. 10.1, pool grown l per query    yes (10.3)         posterior mean
``mvr``                max volume removal (Sadigh 2017)    no (as published)  posterior mean
``entropy``            max information gain (Biyik 2019)   no (thesis 7.4)    posterior mean
``random``             a uniformly random pair             no                 posterior mean
=====================  ==================================  =================  =====================

The user model each assumes (``model``, :data:`~.posterior.MODELS`): MERR the constant accuracy
``p_hat`` (eqs. 6.2, 6.3) by default or the logistic model with ``beta_hat`` averaged over each
region (the pair-dependent ``p^{ij}`` eq. 6.2 allows; :mod:`.merr_logistic`, which also replaces
eq. 6.10's score by the expected region error); regret and random that one by default (eqs. 7.6, 7.11) or the logistic
model; MVR Sadigh et al.'s ``min(1, exp(...))`` potential and entropy the logistic model, both
with scale ``beta_hat``. Strategies on the logistic or volume model (``sampled``) draw their
posterior by Metropolis-Hastings; the others weigh the pool's weights. ``keep_current=True``
forces every strategy to keep the current path (the fleet does: the robot drives it while the
operator answers). No strategy ever asks about two equivalent candidates (``Pool.equivalent``,
the scale-aware tolerance of :mod:`.candidates`).

The answerability guard (:mod:`.guard`, ``min_accuracy``; off by default, 0.55 at the coin-flip
line) drops, for every
strategy but ``random``, the pairs whose posterior-predicted accuracy
``a(i, j) = E_post[max(P, 1 - P)]`` is below ``min_accuracy``, ``P`` the Boltzmann likelihood of
the answer (:func:`.guard.predicted_accuracy`), and the strategy maximizes its score over the
rest (its best pair when none is left). The posterior is the strategy's own: its samples
(MVR, entropy), its weights of the pool (regret), its region posterior spread evenly over each
region's weights (MERR). So is the scale: ``beta_hat`` for the logistic and volume models (Sadigh
et al.'s potential normalized over the two answers is the logistic), and for the constant
accuracy, which predicts ``p_hat`` for every pair, the scale of the Boltzmann user whose accuracy
on a random question of the pool is ``p_hat`` (:func:`.guard.implied_beta`). ``random`` stays the
peers' unfiltered baseline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning import defaults
from shared.learning.probabilistic import baselines, guard, merr, merr_logistic, regret
from shared.learning.probabilistic.candidates import Pool
from shared.learning.probabilistic.posterior import check_accuracy, metropolis, model_loglik, normalized
from shared.learning.probabilistic.priors import Prior
from shared.planning.accuracy import ERROR_FORMS

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
STRATEGIES = ("merr", "regret", "regret-incremental", "mvr", "entropy", "random")
KEEPS_CURRENT = {"merr": True, "regret": False, "regret-incremental": True, "mvr": False, "entropy": False}
MODELS_OF = {  # the user models a strategy may assume; the first is its default
    "merr": ("accuracy", "logistic"),
    "regret": ("accuracy", "logistic"),
    "regret-incremental": ("accuracy", "logistic"),
    "mvr": ("volume",),
    "entropy": ("logistic",),
    "random": ("accuracy", "logistic"),
}


@dataclass(frozen=True)
class LearnerConfig:
    strategy: str
    p_hat: float = defaults.P_HAT
    beta_hat: float = 1.0
    posterior_samples: int = 100
    mh_steps: int = 60
    per_iteration: int = defaults.PER_ITERATION  # l of thesis 10.3: new weights planned per query (regret-incremental)
    keep_current: bool | None = None
    model: str | None = None  # the user model assumed; None: the strategy's default (MODELS_OF)
    regret_form: str = "ratio"  # ratio (eq. 7.7), reward-ratio (thesis 7.4) or difference
    region_prior: str = "volume"  # MERR's region prior: volume under the weight prior, or uniform
    min_accuracy: float = guard.MIN_ACCURACY  # the answerability guard (:mod:`.guard`); 0 turns it off

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise InvalidInput("strategy", "one of " + ", ".join(STRATEGIES), self.strategy)
        check_accuracy(self.p_hat)
        if not self.beta_hat > 0:
            raise InvalidInput("beta_hat", "a positive scale", self.beta_hat)
        if self.posterior_samples < 2 or self.per_iteration < 1:
            raise InvalidInput("posterior_samples", "at least 2 samples and 1 new weight per query")
        allowed = MODELS_OF[self.strategy]
        if self.model is not None and self.model not in allowed:
            raise InvalidInput("model", f"for {self.strategy}: " + " or ".join(allowed), self.model)
        if self.regret_form not in ERROR_FORMS:
            raise InvalidInput("regret_form", "one of " + ", ".join(ERROR_FORMS), self.regret_form)
        if self.region_prior not in merr.REGION_PRIORS:
            raise InvalidInput("region_prior", "one of " + ", ".join(merr.REGION_PRIORS), self.region_prior)
        guard.check_min_accuracy(self.min_accuracy)

    @property
    def keeps_current(self) -> bool:
        return KEEPS_CURRENT.get(self.strategy, False) if self.keep_current is None else self.keep_current

    @property
    def user_model(self) -> str:
        return self.model or MODELS_OF[self.strategy][0]

    @property
    def sampled(self) -> bool:
        """Whether the posterior is drawn by Metropolis-Hastings (else: weights of the pool's weights)."""
        return self.strategy in ("mvr", "entropy") or (self.strategy == "random" and self.user_model == "logistic")


class Learner:
    """One simulated or live learning run: answers are rows ``h = phi(preferred) - phi(other)``."""

    def __init__(self, config: LearnerConfig, rng: np.random.Generator, sampler: Prior | None = None) -> None:
        self.config, self.rng = config, rng
        self.sampler = sampler  # the prior the posterior samples are drawn under; None: the pool's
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

    def _loglik(self, dim: int, w: FloatArray) -> FloatArray:
        cfg = self.config
        return model_loglik(cfg.user_model, self._h(dim), w, p=cfg.p_hat, beta=cfg.beta_hat)

    # -- posteriors ------------------------------------------------------------------------
    def pool_posterior(self, pool: Pool) -> FloatArray:
        """Posterior over the pool's weights under the assumed model (eq. 7.11 for constant accuracy)."""
        return normalized(self._loglik(pool.dim, pool.weights))

    def samples(self, pool: Pool) -> FloatArray:
        """Posterior samples under the assumed model (one per chain), updated once per answer, drawn
        under ``sampler`` (the pool's prior when None)."""
        cfg = self.config
        prior = self.sampler or pool.prior
        if self._chains is None:
            self._chains = prior.sample(cfg.posterior_samples, self.rng)
            self._chains_at = -1
        if self._chains_at != self.answers:
            steps = cfg.mh_steps * (3 if self._chains_at < 0 else 1)
            self._chains = metropolis(lambda w: self._loglik(pool.dim, w), prior, self._chains, self.rng, steps=steps)
            self._chains_at = self.answers
        return self._chains

    def forget_samples(self) -> None:
        """Drop the chains: the next :meth:`samples` starts again from prior draws."""
        self._chains, self._chains_at = None, -1

    def region_posterior(self, pool: Pool) -> FloatArray:
        """MERR's posterior over regions (eq. 6.5) under its user model: constant ``p_hat`` or logistic ``beta_hat``."""
        cfg = self.config
        if cfg.user_model == "logistic":
            return merr_logistic.region_posterior(pool, self._h(pool.dim), cfg.beta_hat, cfg.region_prior)
        return merr.region_posterior(pool, self._h(pool.dim), cfg.p_hat, cfg.region_prior)

    # -- queries -----------------------------------------------------------------------------
    def query(self, pool: Pool, current: int, w_current: FloatArray) -> tuple[int, int] | None:
        """The next pair of candidate indices (first = the current path when it is kept); never equivalent ones.

        Each strategy scores its candidate pairs and :func:`.guard.first_answerable` picks the best
        one the learner predicts to be answered right with probability ``min_accuracy`` or more.
        """
        cfg = self.config
        keep, truncated = cfg.keeps_current, False
        if cfg.strategy == "merr":
            q = self.region_posterior(pool)
            pairs = baselines.pairs_with(current, pool.n)
            if cfg.user_model == "logistic":  # the expected region error (:mod:`.merr_logistic`)
                scores = -merr_logistic.expected_error(pool, q, current, cfg.beta_hat)[pairs[:, 1]]
            else:  # eq. 6.10
                scores = -merr.expected_left(pool, q, current, cfg.p_hat)[pairs[:, 1]]
            pi = merr.weight_posterior(pool, q)
        elif cfg.strategy in ("regret", "regret-incremental"):
            pi = self.pool_posterior(pool)
            if keep:
                per_weight = regret.regret_against_scores(pool, pi, current, w_current, 1.0, form=cfg.regret_form)
                best = np.full(pool.n, -np.inf)
                np.maximum.at(best, pool.opt, per_weight)
                pairs = baselines.pairs_with(current, pool.n)
                scores = best[pairs[:, 1]]
            else:
                pairs, scores = candidate_pairs(pool, regret.regret_pair_scores(pool, pi, cfg.regret_form))
                truncated = True
        else:
            pairs = distinguishable(
                pool, baselines.pairs_with(current, pool.n) if keep else baselines.all_pairs(pool.n)
            )
            if not len(pairs):
                return None
            if cfg.strategy == "random":
                best_pair = pairs[int(self.rng.integers(len(pairs)))]
                return int(best_pair[0]), int(best_pair[1])
            score_of = baselines.volume_removal if cfg.strategy == "mvr" else baselines.information_gain
            weights = self.samples(pool)
            scores = score_of(weights, pool.features, pairs, cfg.beta_hat)
            pi = np.full(weights.shape[0], 1.0 / weights.shape[0])
        weights = self.samples(pool) if cfg.sampled else pool.weights
        beta = self.guard_beta(pool)

        def accuracy(part: IntArray) -> FloatArray:
            return guard.predicted_accuracy(weights, pi, pool.features, part, beta)

        k = guard.first_answerable(pairs, scores, accuracy, cfg.min_accuracy)
        if k is not None and truncated and accuracy(pairs[k : k + 1])[0] < cfg.min_accuracy:  # look at every pair
            pairs, scores = candidate_pairs(pool, regret.regret_pair_scores(pool, pi, cfg.regret_form), top=None)
            k = guard.first_answerable(pairs, scores, accuracy, cfg.min_accuracy)
        return None if k is None else (int(pairs[k, 0]), int(pairs[k, 1]))

    def guard_beta(self, pool: Pool) -> float:
        """The guard's Boltzmann scale: ``beta_hat``, or the one ``p_hat`` implies (:func:`.guard.implied_beta`)."""
        cfg = self.config
        return cfg.beta_hat if cfg.user_model in ("logistic", "volume") else guard.implied_beta(pool, cfg.p_hat)

    def proposal(self, pool: Pool, count: int) -> FloatArray:
        """``count`` informative new weights (thesis 10.3): posterior draws of the pool, jittered.

        Half are resampled from the pool's weights by posterior and moved by a Gaussian step of
        a tenth of the box side (or of the radius), projected back on the prior; the other half
        are prior draws, so regions no answer has pointed at yet still get found.
        """
        post = self.pool_posterior(pool)
        k = count // 2
        picks = pool.weights[self.rng.choice(pool.weights.shape[0], size=k, p=post)]
        moved = pool.prior.project(pool.prior.propose(picks, 0.1, self.rng))
        return np.vstack([moved, pool.prior.sample(count - k, self.rng)])

    # -- estimates ---------------------------------------------------------------------------
    def estimate(self, pool: Pool) -> tuple[FloatArray, int]:
        """The learned weight and the candidate optimal for it."""
        cfg = self.config
        if cfg.strategy == "merr":
            r = int(np.argmax(self.region_posterior(pool)))
            return merr.region_weight(pool, r), r
        w = self.samples(pool).mean(axis=0) if cfg.sampled else self.pool_posterior(pool) @ pool.weights
        return w, pool.optimal(w)

    def summary(self, pool: Pool, top: int = 5) -> dict[str, object]:
        """Posterior mean and spread per weight, and for MERR the most likely regions."""
        if self.config.sampled:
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


def candidate_pairs(pool: Pool, by_weight: FloatArray, top: int | None = 4096) -> tuple[IntArray, FloatArray]:
    """Candidate pairs (i < j) in descending order of their best weight pair's score, and that score.

    ``by_weight[m, n]`` scores the pair of weights (m, n), i.e. the candidates ``(opt[m], opt[n])``;
    a candidate pair scores the best of its weight pairs. Only the ``top`` best weight pairs are
    read (all with None): the guard rarely needs to look further. Equivalent pairs are left out.
    """
    flat = by_weight.ravel()
    k = flat.size if top is None else min(flat.size, top)
    best = np.argpartition(-flat, k - 1)[:k] if k < flat.size else np.arange(flat.size)
    best = best[np.argsort(-flat[best], kind="stable")]
    m, n = np.divmod(best, by_weight.shape[1])
    a, b = pool.opt[m], pool.opt[n]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    _, first = np.unique(lo * pool.n + hi, return_index=True)
    first.sort()
    first = first[~pool.equivalent[lo[first], hi[first]]]
    return np.column_stack([lo[first], hi[first]]).astype(np.int64), np.asarray(flat[best[first]], dtype=np.float64)


def distinguishable(pool: Pool, pairs: IntArray) -> IntArray:
    """The pairs (n x 2) whose candidates are not equivalent (the near-duplicate guard)."""
    return pairs[~pool.equivalent[pairs[:, 0], pairs[:, 1]]] if len(pairs) else pairs
