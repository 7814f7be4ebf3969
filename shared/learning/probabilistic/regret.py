"""Maximum regret (thesis chapter 7) and its sample-free, keep-the-current-path variant (10.3).

Regret of the path P optimal for ``w^P`` under ``w^Q`` is ``r(w^P, w^Q) = c(P, w^Q) / c*(w^Q)``
(eq. 7.7), exactly the cost ratio: costs must be positive. The probabilistic symmetric regret of
a pair is ``R(w^P, w^Q) = P(w^P | U) P(w^Q | U) (r(w^P, w^Q) + r(w^Q, w^P))`` (eq. 7.12); the query
is its maximizer over the pool's weights (eq. 7.13, Algorithm 6), or, with the current path P
kept, ``argmax_{w^Q} R(w^P, w^Q)`` (eq. 10.1).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic.candidates import Pool

FloatArray = npt.NDArray[np.float64]


def optimal_costs(pool: Pool) -> FloatArray:
    """``c*(w_m) = min_n C[m, n]`` (eq. 7.2); refused when not positive (the regret is a ratio)."""
    best = pool.costs[np.arange(pool.costs.shape[0]), pool.opt]
    if (best <= 0).any():
        raise InvalidInput("features", "candidates whose optimal cost is positive for every weight (eq. 7.7)")
    return best


def regret_matrix(pool: Pool) -> FloatArray:
    """``Rg[m, n] = r(w_m, w_n) = C[n, opt[m]] / c*(w_n)`` for all weight pairs (eq. 7.7)."""
    return pool.costs[:, pool.opt].T / optimal_costs(pool)[None, :]


def probabilistic_regret(pool: Pool, posterior: FloatArray) -> FloatArray:
    """``R[m, n] = P(w_m | U) P(w_n | U) (r(w_m, w_n) + r(w_n, w_m))`` (eq. 7.12) for all weight pairs."""
    rg = regret_matrix(pool)
    return np.asarray(posterior[:, None] * posterior[None, :] * (rg + rg.T), dtype=np.float64)


def max_regret_pair(pool: Pool, posterior: FloatArray) -> tuple[int, int] | None:
    """Weights (m, n) maximizing eq. 7.12 over all pairs whose optimal paths differ (eq. 7.13)."""
    score = probabilistic_regret(pool, posterior)
    score[pool.opt[:, None] == pool.opt[None, :]] = -np.inf
    k = int(np.argmax(score))
    m, n = divmod(k, score.shape[1])
    return None if not np.isfinite(score[m, n]) else (m, n)


def max_regret_against(
    pool: Pool, posterior: FloatArray, current: int, w_current: FloatArray, post_current: float
) -> int | None:
    """Eq. 10.1: the weight n maximizing ``R(w^P, w_n)`` for the kept path P = candidate ``current``.

    ``w_current`` is the weight P was found optimal for and ``post_current`` its posterior.
    """
    cstar = optimal_costs(pool)
    cstar_p = float(np.min(pool.features @ w_current))
    if cstar_p <= 0:
        raise InvalidInput("features", "a positive optimal cost for the current path's weight (eq. 7.7)")
    r_pq = pool.costs[:, current] / cstar  # r(w^P, w_n)
    r_qp = (pool.features[pool.opt] @ w_current) / cstar_p  # r(w_n, w^P): Q_n evaluated by w^P
    score = post_current * posterior * (r_pq + r_qp)
    score[pool.opt == current] = -np.inf
    n = int(np.argmax(score))
    return None if not np.isfinite(score[n]) else n
