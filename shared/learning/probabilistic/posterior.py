"""Posteriors over weights given answers ``h_k = phi(preferred) - phi(other)`` (rows are costs).

The models (:data:`MODELS`) a learner may assume of its user:

* ``accuracy`` (eqs. 6.2, 7.10, 7.11): ``P(w | U) ~ prod_k (p if h_k . w <= 0 else 1 - p)``;
* ``logistic`` (Biyik et al. 2019, eq. 7.14 for costs): ``P(w | U) ~ prod_k 1 / (1 + exp(beta h_k . w))``;
* ``volume`` (Sadigh et al. 2017): ``P(w | U) ~ prod_k min(1, exp(-beta h_k . w))``, the potential
  their sampler uses (an answer consistent with ``w`` costs nothing, an inconsistent one decays
  exponentially with the cost gap).

Priors are uniform on a box, the unit ball or the unit sphere (:mod:`.priors`). Posterior
samples come from a vectorized random-walk Metropolis-Hastings: all chains step together, one
numpy pass per step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic.priors import Prior

FloatArray = npt.NDArray[np.float64]
LogLik = Callable[[FloatArray], FloatArray]
MODELS = ("accuracy", "logistic", "volume")


def check_accuracy(p: float) -> float:
    if not 0.5 < p <= 1.0:
        raise InvalidInput("p_hat", "an assumed accuracy in (0.5, 1]", p)
    return float(p)


def accuracy_loglik(h: FloatArray, w: FloatArray, p: float) -> FloatArray:
    """``sum_k log(p if h_k . w <= 0 else 1 - p)`` for every weight row of ``w`` (eqs. 7.10-7.11)."""
    if h.shape[0] == 0:
        return np.zeros(w.shape[0])
    agree = (w @ h.T) <= 1e-12
    lo = np.log(max(1.0 - p, 1e-300))
    return np.asarray(agree.sum(axis=1) * np.log(p) + (~agree).sum(axis=1) * lo, dtype=np.float64)


def logistic_loglik(h: FloatArray, w: FloatArray, beta: float) -> FloatArray:
    """``sum_k -log(1 + exp(beta h_k . w))`` for every weight row of ``w``."""
    if h.shape[0] == 0:
        return np.zeros(w.shape[0])
    return np.asarray(-np.logaddexp(0.0, beta * (w @ h.T)).sum(axis=1), dtype=np.float64)


def volume_loglik(h: FloatArray, w: FloatArray, beta: float) -> FloatArray:
    """``sum_k min(0, -beta h_k . w)`` for every weight row of ``w`` (Sadigh et al. 2017's potential)."""
    if h.shape[0] == 0:
        return np.zeros(w.shape[0])
    return np.asarray(np.minimum(0.0, -beta * (w @ h.T)).sum(axis=1), dtype=np.float64)


def model_loglik(model: str, h: FloatArray, w: FloatArray, *, p: float, beta: float) -> FloatArray:
    """The log-likelihood of ``model`` (one of :data:`MODELS`) for every weight row of ``w``."""
    if model == "accuracy":
        return accuracy_loglik(h, w, p)
    if model == "logistic":
        return logistic_loglik(h, w, beta)
    if model == "volume":
        return volume_loglik(h, w, beta)
    raise InvalidInput("model", "one of " + ", ".join(MODELS), model)


def normalized(logw: FloatArray) -> FloatArray:
    """Probabilities from log weights (softmax, stable)."""
    z = np.exp(logw - logw.max())
    return np.asarray(z / z.sum(), dtype=np.float64)


def metropolis(
    loglik: LogLik,
    prior: Prior,
    init: FloatArray,
    rng: np.random.Generator,
    *,
    steps: int = 60,
    step_size: float = 0.15,
) -> FloatArray:
    """Random-walk Metropolis-Hastings on a uniform prior, every chain at once.

    Parameters
    ----------
    loglik
        Log-likelihood of a batch of weights (C x D) -> (C,).
    prior
        The uniform prior: box (fixed coordinates, lower == upper, never move), unit ball or sphere.
    init
        Starting weights, one row per chain (C x D), projected on the prior; the result has one
        sample per chain.
    steps
        Proposals per chain (:meth:`Prior.propose`, symmetric, ``step_size`` times the box side
        or the radius), accepted with probability ``min(1, L(w') / L(w))`` when inside the prior.
    """
    w = prior.project(init)
    cur = loglik(w)
    for _ in range(steps):
        prop = prior.propose(w, step_size, rng)
        inside = prior.inside(prop)
        new = np.full(w.shape[0], -np.inf)
        if inside.any():
            new[inside] = loglik(prop[inside])
        accept = inside & (np.log(rng.random(w.shape[0])) < new - cur)
        w = np.where(accept[:, None], prop, w)
        cur = np.where(accept, new, cur)
    return w
