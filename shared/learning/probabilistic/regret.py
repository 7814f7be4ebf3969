"""Maximum regret (thesis chapter 7) and its sample-free, keep-the-current-path variant (10.3).

The regret of the path P optimal for ``w^P`` under ``w^Q`` (Definition 7) comes in one of three
forms (:data:`~shared.planning.metrics.ERROR_FORMS`, computed by the checked
:func:`~shared.planning.metrics.relative_error`, ``c = c(P, w^Q)``, ``c* = c*(w^Q)``):

* ``ratio``: ``r = c / c*`` (eq. 7.7), for costs positive under every pool weight;
* ``reward-ratio``: ``r = 1 - R / R*`` with ``R = -c`` (thesis 7.4, Driver), for rewards whose
  optimum is positive under every pool weight;
* ``difference``: ``r = c - c* = R* - R``, for features and weights of any sign.

The probabilistic symmetric regret of a pair is ``R(w^P, w^Q) = P(w^P | U) P(w^Q | U) (r(w^P, w^Q)
+ r(w^Q, w^P))`` (eq. 7.12); the query is its maximizer over the pool's weights (eq. 7.13,
Algorithm 6), or, with the current path P kept, ``argmax_{w^Q} R(w^P, w^Q)`` (eq. 10.1). Pairs of
equivalent candidates (``Pool.equivalent``) are never a query.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.learning.probabilistic.candidates import Pool
from shared.planning.accuracy import relative_error

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def offset(form: str) -> float:
    """The regret at the optimum: 1 for the ratio of eq. 7.7, 0 for the other forms."""
    return 1.0 if form == "ratio" else 0.0


def optimal_costs(pool: Pool) -> FloatArray:
    """``c*(w_m) = min_n C[m, n]`` (eq. 7.2)."""
    return np.asarray(pool.costs[np.arange(pool.costs.shape[0]), pool.opt], dtype=np.float64)


def regret_matrix(pool: Pool, form: str = "ratio") -> FloatArray:
    """``Rg[m, n] = r(w_m, w_n)``: candidate ``opt[m]`` under weight ``w_n`` (cost ``C[n, opt[m]]``)."""
    m = np.arange(pool.weights.shape[0])
    err = relative_error(
        pool.costs[:, pool.opt].T, optimal_costs(pool)[None, :], form, candidate=pool.opt[:, None], weight=m[None, :]
    )
    return np.asarray(err + offset(form), dtype=np.float64)


def symmetric_regret(pool: Pool, form: str = "ratio") -> tuple[FloatArray, BoolArray]:
    """``r(w_m, w_n) + r(w_n, w_m)`` for all weight pairs, and which pairs' optimal paths are equivalent.

    Both depend on the pool alone: computed once per pool and form and kept in ``pool.memo``.
    """
    key = ("symmetric regret", form)
    if key not in pool.memo:
        rg = regret_matrix(pool, form)
        pool.memo[key] = (rg + rg.T, pool.equivalent[pool.opt[:, None], pool.opt[None, :]])
    found = pool.memo[key]
    assert isinstance(found, tuple)
    return found[0], found[1]


def probabilistic_regret(pool: Pool, posterior: FloatArray, form: str = "ratio") -> FloatArray:
    """``R[m, n] = P(w_m | U) P(w_n | U) (r(w_m, w_n) + r(w_n, w_m))`` (eq. 7.12) for all weight pairs."""
    sym, _ = symmetric_regret(pool, form)
    return np.asarray(posterior[:, None] * sym * posterior[None, :], dtype=np.float64)


def regret_pair_scores(pool: Pool, posterior: FloatArray, form: str = "ratio") -> FloatArray:
    """Eq. 7.12 for all weight pairs, -1 (times the posteriors) where the optimal paths are equivalent.

    Regrets are >= 0, so a masked pair never beats a real one; the mask is kept in ``pool.memo``.
    """
    key = ("masked symmetric regret", form)
    if key not in pool.memo:
        sym, same = symmetric_regret(pool, form)
        pool.memo[key] = np.where(same, -1.0, sym)
    masked = pool.memo[key]
    assert isinstance(masked, np.ndarray)
    return np.asarray(posterior[:, None] * masked * posterior[None, :], dtype=np.float64)


def max_regret_pair(pool: Pool, posterior: FloatArray, form: str = "ratio") -> tuple[int, int] | None:
    """Weights (m, n) maximizing eq. 7.12 over all pairs whose optimal paths are not equivalent (eq. 7.13)."""
    score = regret_pair_scores(pool, posterior, form)
    m, n = divmod(int(np.argmax(score)), score.shape[1])
    return None if pool.equivalent[pool.opt[m], pool.opt[n]] else (m, n)


def regret_against_scores(
    pool: Pool,
    posterior: FloatArray,
    current: int,
    w_current: FloatArray,
    post_current: float,
    *,
    form: str = "ratio",
) -> FloatArray:
    """Eq. 10.1's ``R(w^P, w_n)`` for every pool weight n, with P = candidate ``current`` kept.

    ``w_current`` is the weight P was found optimal for and ``post_current`` its posterior;
    ``c*(w^P)`` is the best cost over the pool's candidates; -inf where ``opt[n]`` is equivalent to P.
    """
    c_p = pool.features @ w_current
    r_pq = relative_error(
        pool.costs[:, current], optimal_costs(pool), form, candidate=current, weight=np.arange(pool.weights.shape[0])
    )
    r_qp = relative_error(c_p[pool.opt], float(c_p.min()), form, candidate=pool.opt, weight="w^P")
    score = post_current * posterior * (r_pq + r_qp + 2.0 * offset(form))
    score[pool.equivalent[current, pool.opt]] = -np.inf
    return np.asarray(score, dtype=np.float64)


def max_regret_against(
    pool: Pool,
    posterior: FloatArray,
    current: int,
    w_current: FloatArray,
    post_current: float,
    *,
    form: str = "ratio",
) -> int | None:
    """Eq. 10.1: the weight n maximizing :func:`regret_against_scores` (None: every path is equivalent to P)."""
    score = regret_against_scores(pool, posterior, current, w_current, post_current, form=form)
    n = int(np.argmax(score))
    return None if not np.isfinite(score[n]) else n
