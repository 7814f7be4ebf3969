"""Posteriors over weights given answers ``h_k = phi(preferred) - phi(other)``.

* constant accuracy (eqs. 6.2, 7.10, 7.11): ``P(w | U) ~ prod_k (p if h_k . w <= 0 else 1 - p)``;
* logistic (the volume-removal and entropy user model of Sadigh et al. 2017 and Biyik et al.
  2019, eq. 7.14 for costs): ``P(w | U) ~ prod_k 1 / (1 + exp(beta h_k . w))``.

Priors are uniform on the box ``[lower, upper]``. Posterior samples come from a vectorized
random-walk Metropolis-Hastings: all chains step together, one numpy pass per step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
LogLik = Callable[[FloatArray], FloatArray]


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


def normalized(logw: FloatArray) -> FloatArray:
    """Probabilities from log weights (softmax, stable)."""
    z = np.exp(logw - logw.max())
    return np.asarray(z / z.sum(), dtype=np.float64)


def metropolis(
    loglik: LogLik,
    lower: FloatArray,
    upper: FloatArray,
    init: FloatArray,
    rng: np.random.Generator,
    *,
    steps: int = 60,
    step_size: float = 0.15,
) -> FloatArray:
    """Random-walk Metropolis-Hastings on the uniform box prior, every chain at once.

    Parameters
    ----------
    loglik
        Log-likelihood of a batch of weights (C x D) -> (C,).
    lower, upper
        The prior box (D,); fixed coordinates (lower == upper) never move.
    init
        Starting weights, one row per chain (C x D); the result has one sample per chain.
    steps
        Proposals per chain; a proposal is ``w + step_size (upper - lower) N(0, I)``,
        accepted with probability ``min(1, L(w') / L(w))`` when inside the box.
    """
    span = upper - lower
    w = np.clip(init, lower, upper)
    cur = loglik(w)
    for _ in range(steps):
        prop = w + step_size * span * rng.standard_normal(w.shape)
        inside = np.all((prop >= lower) & (prop <= upper), axis=1)
        new = np.full(w.shape[0], -np.inf)
        if inside.any():
            new[inside] = loglik(prop[inside])
        accept = inside & (np.log(rng.random(w.shape[0])) < new - cur)
        w = np.where(accept[:, None], prop, w)
        cur = np.where(accept, new, cur)
    return w
