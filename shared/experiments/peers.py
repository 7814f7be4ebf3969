"""The peers' protocol on finite candidate sets, and public-style candidate sets to run it on.

The protocol of Biyik et al. 2019 ("asking easy questions"), APReL and the regret code of
Wilde et al. 2021 (reward-learning-scale-feedback), as thesis 7.4 ran it for *Driver*:

* candidates are trajectories' reward features (to maximize; they may be negative);
* hidden user weights are uniform on the unit sphere (mixed signs), answering as Boltzmann users
  ``P(A over B) = 1 / (1 + exp(-beta (R_A - R_B)))`` (eq. 7.14) with beta 1, 5 and 20;
* every learner knows beta (``beta_hat = beta``) and puts a uniform prior on the unit sphere
  (the user's own model; the peers' samplers draw in the unit ball and normalize the samples);
* per iteration: the alignment ``m = w_user . w_hat / (|w_user| |w_hat|)`` of the estimate and
  the relative reward ``(R(P_hat) - R_min) / (R* - R_min)`` of the candidate optimal for it,
  both under ``w_user`` over the file's set; the probability of the right answer to each query;
* the random baseline asks uniformly random pairs and estimates by the logistic posterior, as
  the peers' random querying does.

Each trial draws one user and one pool of prior weights shared by every strategy and beta, so
the strategies are compared on the same users.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.experiments.probabilistic import FileOracle, SessionRecord, simulate
from shared.learning.probabilistic.candidates import CandidateFile
from shared.learning.probabilistic.guard import MIN_ACCURACY
from shared.learning.probabilistic.learners import LearnerConfig
from shared.learning.probabilistic.priors import Prior
from shared.learning.probabilistic.users import HiddenWeights, SimulatedUser

FloatArray = npt.NDArray[np.float64]
BETAS = (1.0, 5.0, 20.0)
MERR_MODELS = ("logistic", "accuracy", "both")


def peer_strategies(
    beta: float, form: str, min_accuracy: float = MIN_ACCURACY, merr_model: str = "logistic"
) -> list[tuple[str, LearnerConfig]]:
    """The strategies compared, each with its thesis or published settings, knowing the users' beta.

    Under the peers' protocol every learner is told the users' model, so MERR (both region priors)
    uses the users' Boltzmann ``beta`` through the pair-dependent accuracy eq. 6.2 allows
    (:mod:`~shared.learning.probabilistic.merr_logistic`), as MVR and entropy do. Regret keeps
    ``p_hat = 0.85`` in ``form``, as thesis 7.4 ran it on *Driver*; random estimates by the logistic
    posterior. All but random with the answerability guard at ``min_accuracy``
    (:mod:`~shared.learning.probabilistic.guard`). ``merr_model`` (:data:`MERR_MODELS`): ``logistic``
    (the protocol's MERR, rows ``merr`` and ``merr (uniform regions)``); ``accuracy``, the thesis'
    constant ``p_hat = 0.9`` of 6.3 instead (rows ``merr (p_hat 0.9)``, ...), which ignores how hard a
    pair is to answer; ``both``. :func:`run_peers` seeds every row by its place in the full list, so no
    row's random stream depends on the choice.
    """
    if merr_model not in MERR_MODELS:
        raise InvalidInput("merr_model", "one of " + ", ".join(MERR_MODELS), merr_model)
    g = min_accuracy
    rows = [
        ("merr (p_hat 0.9)", LearnerConfig("merr", p_hat=0.9, min_accuracy=g)),
        ("merr (p_hat 0.9, uniform regions)", LearnerConfig("merr", p_hat=0.9, region_prior="uniform", min_accuracy=g)),
        ("regret", LearnerConfig("regret", p_hat=0.85, regret_form=form, min_accuracy=g)),
        ("regret-incremental", LearnerConfig("regret-incremental", p_hat=0.85, regret_form=form, min_accuracy=g)),
        ("mvr", LearnerConfig("mvr", beta_hat=beta, min_accuracy=g)),
        ("entropy", LearnerConfig("entropy", beta_hat=beta, min_accuracy=g)),
        ("random", LearnerConfig("random", beta_hat=beta, model="logistic")),
        ("merr", LearnerConfig("merr", beta_hat=beta, model="logistic", min_accuracy=g)),
        (
            "merr (uniform regions)",
            LearnerConfig("merr", beta_hat=beta, model="logistic", region_prior="uniform", min_accuracy=g),
        ),
    ]
    return [row for row in rows if runs_under(row[1], merr_model)]


def runs_under(cfg: LearnerConfig, merr_model: str) -> bool:
    """Whether a strategy of :func:`peer_strategies` runs under ``merr_model`` (every non-MERR one does)."""
    return cfg.strategy != "merr" or merr_model in ("both", cfg.user_model)


@dataclass
class PeerRun:
    candidates: str
    beta: float
    strategy: str
    trial: int
    record: SessionRecord


def run_peers(
    name: str,
    source: CandidateFile,
    *,
    form: str,
    betas: tuple[float, ...] = BETAS,
    trials: int,
    iterations: int = 10,
    samples: int = 1000,
    seed: int = 0,
    progress: Callable[[Iterator[int]], Iterator[int]] | None = None,
    min_accuracy: float = MIN_ACCURACY,
    merr_model: str = "logistic",
) -> list[PeerRun]:
    """Every strategy of :func:`peer_strategies` at every beta on ``trials`` unit-sphere users."""
    users = HiddenWeights(Prior.named("sphere", source.lower, source.upper))
    out: list[PeerRun] = []
    steps: Iterator[int] = iter(range(trials))
    for trial in progress(steps) if progress else steps:
        w_user = users.draw(trial, np.random.default_rng([seed, trial, 0]))
        pool = source.pool(np.random.default_rng([seed, trial, 1]), samples)
        for b, beta in enumerate(betas):
            user = SimulatedUser(w_user, "boltzmann", beta=beta)
            for s, (label, cfg) in enumerate(peer_strategies(beta, form, min_accuracy, "both")):
                if not runs_under(cfg, merr_model):
                    continue  # skipped, so that the others keep their random streams
                rng = np.random.default_rng([seed, trial, 2, b, s])
                given = None if cfg.strategy == "regret-incremental" else pool
                rec = simulate(
                    cfg, FileOracle(source), user, iterations=iterations, rng=rng, pool=given, error_form=form
                )
                out.append(PeerRun(name, beta, label, trial, rec))
    return out


def public_style_set(
    n_weights: int, dim: int, *, near_duplicates: int, rng: np.random.Generator, cloud: int = 20000
) -> tuple[FloatArray, FloatArray]:
    """Reward features of candidate trajectories and the weight each is optimal for, like the peers' sets.

    A cloud of ``cloud`` trajectories' features, uniform in an ellipsoid shifted so that about a
    third of the values are negative (``phi = z A + b``, ``z`` uniform in the unit ball); for
    ``n_weights`` weights uniform on the unit sphere the candidate is the cloud's reward
    maximizer (the thesis' look-up table of pre-sampled paths, 7.4). Exact repeats are dropped;
    then ``near_duplicates`` candidates are copied with a perturbation of 1e-6 of the features'
    spread (with their weights), as numerical optimizers return them.
    """
    g = rng.standard_normal((cloud, dim))
    z = g / np.linalg.norm(g, axis=1, keepdims=True) * rng.random((cloud, 1)) ** (1.0 / dim)
    a = rng.standard_normal((dim, dim)) * rng.uniform(0.2, 1.0, dim)
    phi = z @ a - 0.3 * np.abs(a).sum(axis=0) / np.sqrt(dim)
    w = Prior.named("sphere", np.zeros(dim), np.ones(dim)).sample(n_weights, rng)
    best = np.argmax(w @ phi.T, axis=1)
    _, first = np.unique(best, return_index=True)
    keep = np.sort(first)
    features, weights = phi[best[keep]], w[keep]
    picks = rng.choice(features.shape[0], size=min(near_duplicates, features.shape[0]), replace=False)
    spread = features.max(axis=0) - features.min(axis=0)
    twins = features[picks] + 1e-6 * spread * rng.standard_normal((picks.size, dim))
    order = rng.permutation(features.shape[0] + picks.size)
    return np.vstack([features, twins])[order], np.vstack([weights, weights[picks]])[order]
