"""The answerability guard: no query whose answer the learner itself predicts to be a coin flip.

The near-duplicate guard (``Pool.equivalent``) refuses pairs whose features are equal within the
tolerance. A pair can differ by far more and still be one the user can hardly tell apart: its
cost gap under the weights the learner believes in is tiny. Its answer then carries almost no
information about the user and mostly noise; under a query-independent accuracy (eq. 6.2) the
learner cannot see this (thesis 6.4 names the limitation). This guard drops such pairs, for every
strategy but the random baseline, before the strategy's own maximizer picks one.

It is off by default (``min_accuracy`` 0; :data:`COIN_FLIP`, 0.55, turns it on at the coin-flip
line). Measured at 0.55: on the peers' driving-style set at beta 5 it moved MERR's share of
coin-flip queries from 17 % to 16 % and changed no MVR or entropy query (their own scores already
avoid such pairs); on chapter 6's experiments (one repetition) MERR's trials ending with the
user's region above 0.5 fell from 61 % to 44 % (experiment 1), 94 % to 83 % (2, p = 0.9) and 83 %
to 56 % (2, p = 0.8). Two reasons. The predicted accuracy is a posterior mean: while the posterior
is broad, a pair the user can hardly tell apart has a large cost gap under most posterior weights
and is predicted to be answered right (MERR's coin-flip queries were predicted at 0.57-0.77 where
the user's true P(correct) was 0.51-0.55). And the pairs it does drop are the user's region
against its neighbours, the comparisons eq. 6.10 needs to single the region out (Lemma 3); users
of constant accuracy (chapter 6, experiments 2 and 3) answer those as well as any other.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic.candidates import Pool

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
COIN_FLIP = 0.55  # a coin-flip query: P(correct) below this (the peers' protocol's definition)
MIN_ACCURACY = 0.0  # the default: off (see the module docstring)
CHUNK = 64  # pairs checked at once, in the strategy's score order
CALIBRATION_WEIGHTS = 100
CALIBRATION_PAIRS = 2000


def check_min_accuracy(value: float) -> float:
    if not 0.0 <= value < 1.0:
        raise InvalidInput("min_accuracy", "a predicted accuracy in [0, 1) (0 turns the guard off)", value)
    return float(value)


def predicted_accuracy(
    weights: FloatArray, posterior: FloatArray, features: FloatArray, pairs: IntArray, beta: float
) -> FloatArray:
    """Posterior-predicted probability that the user answers each pair (i, j) right.

    With posterior weights ``w_s`` of mass ``pi_s`` (``sum_s pi_s = 1``) and the Boltzmann answer
    model ``P_s(i over j) = 1 / (1 + exp(beta (c_i - c_j)))`` (eq. 7.14 for costs
    ``c = phi . w``), the answer the model calls right at ``w_s`` has probability
    ``max(P_s, 1 - P_s) = sigma(beta |c_i - c_j|)``, ``sigma(x) = 1 / (1 + exp(-x))``, and

        ``a(i, j) = sum_s pi_s sigma(beta |(phi_i - phi_j) . w_s|)``

    (dimensionless, in [1/2, 1]). 1/2 is a pair the learner expects the user to answer at random,
    1 one it expects to be answered right for sure. ``beta`` is in inverse cost units.
    """
    if not len(pairs):
        return np.zeros(0)
    gap = np.abs(weights @ (features[pairs[:, 0]] - features[pairs[:, 1]]).T)  # (S, pairs), cost units
    with np.errstate(invalid="ignore"):  # beta = inf (p_hat = 1): a tie stays 1/2
        x = np.where(gap > 0, 0.5 * beta * gap, 0.0)
    return np.asarray(posterior @ (0.5 * (1.0 + np.tanh(x))), dtype=np.float64)


def implied_beta(pool: Pool, p_hat: float) -> float:
    """The Boltzmann scale whose accuracy on a random question equals the constant accuracy ``p_hat``.

    A strategy on the constant accuracy of eq. 6.2 predicts ``p_hat`` for every pair, so it cannot
    tell a hard pair from an easy one. The Boltzmann user as accurate *on average* is the scale
    ``beta`` solving ``mean_{m, (i, j)} sigma(beta |(phi_i - phi_j) . w_m|) = p_hat`` over prior
    weights ``w_m`` of the pool and distinct candidate pairs (the calibration thesis 6.3 made by
    hand, "beta such that the user's accuracy is approximately 0.9", run backwards); solved by
    bisection on ``log beta`` (40 steps) on up to 100 weights and 2000 pairs taken at even strides (no
    randomness), cached on the pool. Inverse cost units; inf when ``p_hat`` = 1 or every gap is 0.
    """
    key = ("implied beta", round(p_hat, 12), pool.weights.shape[0], pool.n)
    found = pool.memo.get(key)
    if isinstance(found, float):
        return found
    w = pool.weights[:: max(1, pool.weights.shape[0] // CALIBRATION_WEIGHTS)]
    i, j = np.triu_indices(pool.n, k=1)
    pick = slice(None, None, max(1, i.size // CALIBRATION_PAIRS))
    keep = ~pool.equivalent[i[pick], j[pick]]
    gaps = np.abs(w @ (pool.features[i[pick][keep]] - pool.features[j[pick][keep]]).T).ravel()
    gaps = gaps[gaps > 0]
    beta = float("inf")
    if gaps.size and p_hat < 1.0:

        def mean_acc(b: float) -> float:
            return float(np.mean(0.5 * (1.0 + np.tanh(0.5 * b * gaps))))

        lo, hi = np.log(1e-6 / gaps.max()), np.log(1e6 / np.median(gaps))
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if mean_acc(float(np.exp(mid))) < p_hat else (lo, mid)
        beta = float(np.exp(0.5 * (lo + hi)))
    pool.memo[key] = beta
    return beta


def first_answerable(
    pairs: IntArray, scores: FloatArray, accuracy: Callable[[IntArray], FloatArray], min_accuracy: float
) -> int | None:
    """The index of the best-scoring pair whose predicted accuracy is at least ``min_accuracy``.

    ``argmax_k scores_k`` over the pairs with ``accuracy(pairs_k) >= min_accuracy``, checked in
    chunks in descending score order (so only as many accuracies are computed as needed); when
    every pair falls below, the best-scoring pair (the guard never leaves a strategy without a
    query). None when no pair has a finite score.
    """
    finite = np.isfinite(scores)
    if not finite.any():
        return None
    order = np.flatnonzero(finite)[np.argsort(-scores[finite], kind="stable")]
    if min_accuracy <= 0.5:  # every answer is at least a coin flip: nothing to drop
        return int(order[0])
    for start in range(0, order.size, CHUNK):
        part = order[start : start + CHUNK]
        ok = np.flatnonzero(accuracy(pairs[part]) >= min_accuracy)
        if ok.size:
            return int(part[ok[0]])
    return int(order[0])
