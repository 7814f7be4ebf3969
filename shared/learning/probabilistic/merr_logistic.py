"""MERR with a pair-dependent accuracy: the logistic (Boltzmann) user model over equivalence regions.

Eq. 6.2 allows the accuracy ``p^{ij}`` to depend on the pair ("to model different levels of the
user's accuracy depending on how similar the paths are"); chapter 6 fixes it to a constant
``p_hat`` (:mod:`.merr`). Here it is the Boltzmann accuracy of eq. 7.14 at the weight ``w``,
``p^{ij}(w) = sigma(beta (c_j(w) - c_i(w)))`` for "P^i preferred", ``sigma(x) = 1 / (1 + e^{-x})``,
``c(w) = phi . w`` (cost units, ``beta`` in inverse cost units), averaged over the weights of
each region, each weighing the same (the pool's weights are prior draws; :func:`.merr.weight_posterior`
spreads a region's mass the same way). Eq. 6.3 then reads, for region ``Omega_n`` holding the
pool's weights ``W_n`` and an answer ``h = phi(preferred) - phi(other)``,

    ``L_n(h) = (1 / |W_n|) sum_{w in W_n} sigma(-beta h . w)``

(dimensionless, in (0, 1)): close to 1 or 0 where the whole region sees a clear gap, close to 1/2
where the pair is a near tie for the region's weights, and near 1/2 too for a region the
hyperplane cuts evenly (the thesis' "cut" case). The posterior over regions is eq. 6.5 with these
likelihoods.

The query score departs from eq. 6.10. With any likelihood, eq. 6.10's expected posterior measure
left after the query (current, j) is ``m^2 + (1 - m)^2``, ``m = sum_n q_n L_n`` the predicted
probability of "current preferred" (:func:`.merr.expected_left`): it only asks that the answer be
unpredictable, and under pair-dependent accuracies the most unpredictable answer is the near tie,
which is a coin flip for every region and teaches nothing. The score here is the expected
error of the region posterior instead, the probability that a region drawn from the posterior
after the answer is not the user's,

    ``E_j = 1 - sum_a (1 / m_a) sum_n q_n^2 L_n(a)^2``, ``a`` in {current, j} preferred,
    ``m_a = sum_n q_n L_n(a)``

(``sum_n q'_n^2`` with ``q'_n = q_n L_n(a) / m_a`` the posterior after answer a, averaged over
the predicted answers). A pair with ``L_n = 1/2`` for every region leaves it at its value before
the query, ``1 - sum_n q_n^2``, and so does any pair every region predicts alike; a pair on which
the regions disagree lowers it (Cauchy-Schwarz: ``sum_a L_n(a)^2 / m_a >= 1`` for every region,
equal only when ``L_n(a) = m_a``), most when the regions that predict "current" and those that
predict "j" hold equal mass and predict it surely: the even split eq. 6.10 aims at, weighed by
how answerable the pair is. Minimized over j with the current path kept (Algorithm 5).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic.candidates import Pool
from shared.learning.probabilistic.merr import exact_regions, region_prior

FloatArray = npt.NDArray[np.float64]


def _sigma(x: FloatArray) -> FloatArray:
    """``1 / (1 + e^{-x})``, written with tanh so that no exponential overflows."""
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * x)), dtype=np.float64)


def check_beta(beta: float) -> float:
    if not (np.isfinite(beta) and beta > 0):
        raise InvalidInput("beta_hat", "a positive, finite Boltzmann scale (inverse cost units)", beta)
    return float(beta)


def region_mean(pool: Pool, per_weight: FloatArray, centre: FloatArray) -> FloatArray:
    """Per candidate region (rows) the mean over its pool weights of ``per_weight`` (M x k).

    An :func:`.merr.exact_regions` region (no pool weight) takes the row ``centre`` gives at its
    LP centre (``centre``: one row per exact region, in their order); any other region without a
    weight gets 1/2 (nothing is known about it).
    """
    k = per_weight.shape[1]
    counts = np.bincount(pool.opt, minlength=pool.n).astype(np.float64)
    sums = np.zeros((pool.n, k))
    np.add.at(sums, pool.opt, per_weight)
    out = np.full((pool.n, k), 0.5)
    has = counts > 0
    out[has] = sums[has] / counts[has, None]
    for row, n in enumerate(exact_regions(pool)):
        out[n] = centre[row]
    return out


def region_likelihood(pool: Pool, h: FloatArray, beta: float) -> FloatArray:
    """``L_n(h_t) = mean_{w in W_n} sigma(-beta h_t . w)`` for every region n and answer row ``h_t`` (N x T).

    ``h`` (T x D) holds ``phi(preferred) - phi(other)`` per answer; eq. 6.3 with the region-averaged
    Boltzmann accuracy (module docstring). Dimensionless.
    """
    beta = check_beta(beta)
    exact = exact_regions(pool)
    centres = np.array([r.centre for r in exact.values()]).reshape(len(exact), pool.dim)
    return region_mean(pool, _sigma(-beta * (pool.weights @ h.T)), _sigma(-beta * (centres @ h.T)))


def region_posterior(pool: Pool, h: FloatArray, beta: float, prior: str = "volume") -> FloatArray:
    """``P(w_user in Omega_n | U) ∝ P(w_user in Omega_n) prod_t L_n(h_t)`` (eq. 6.5 with :func:`region_likelihood`).

    The prior is :func:`.merr.region_prior` (``volume`` or ``uniform``); 0 for a region of neither
    weights nor interior.
    """
    pi = region_prior(pool, prior)
    has = pi > 0
    with np.errstate(divide="ignore"):
        logq = np.log(pi)
        if h.shape[0]:
            logq = logq + np.log(region_likelihood(pool, h, beta)).sum(axis=1)
    q = np.exp(logq - logq[has].max())
    return np.asarray(np.where(has, q, 0.0) / q[has].sum(), dtype=np.float64)


def answer_probability(pool: Pool, current: int, beta: float) -> FloatArray:
    """``L_n(j) = mean_{w in W_n} sigma(beta (c_j(w) - c_current(w)))``: region n's P("current preferred") (N x N)."""
    beta = check_beta(beta)
    gap = pool.costs - pool.costs[:, current][:, None]  # c_j - c_current per weight (M x N)
    exact = exact_regions(pool)
    centres = np.array([r.centre for r in exact.values()]).reshape(len(exact), pool.dim)
    centre_gap = centres @ (pool.features - pool.features[current]).T
    return region_mean(pool, _sigma(beta * gap), _sigma(beta * centre_gap))


def expected_error(pool: Pool, posterior: FloatArray, current: int, beta: float) -> FloatArray:
    """``E_j = 1 - sum_a (1 / m_a) sum_n q_n^2 L_n(a)^2`` for the query (current, j), every j (module docstring).

    ``q`` is the region posterior, ``L_n(current preferred) = L_n(j)`` of :func:`answer_probability`
    and ``L_n(j preferred) = 1 - L_n(j)``. In [0, 1); inf where j is no region (posterior 0) or
    equivalent to the current path.
    """
    like = answer_probability(pool, current, beta)
    q = posterior[:, None]
    out = np.ones(pool.n)
    for lik in (like, 1.0 - like):
        m = (q * lik).sum(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            out -= np.where(m > 0, ((q * lik) ** 2).sum(axis=0) / m, 0.0)
    eligible = region_prior(pool) > 0
    eligible[pool.equivalent[current]] = False
    return np.asarray(np.where(eligible, out, np.inf), dtype=np.float64)
