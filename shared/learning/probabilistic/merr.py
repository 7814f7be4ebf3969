"""Maximum Equivalence Region Removal (thesis chapter 6).

Regions are the pool's candidates; region n holds the prior weights whose optimal candidate
is n. An answer ``h = phi(P^i) - phi(P^j)`` (P^i preferred) has the likelihood of eq. 6.3 for a
region: ``p`` when the whole region lies in ``Lambda^ij = {w : h . w <= 0}``, ``1 - p`` when it
lies wholly outside, 1/2 when the hyperplane cuts it (decided on the region's weights). The
posterior over regions is eq. 6.5; the query keeps the current path and picks the new one by the
greedy rule of eq. 6.10 among the candidates not equivalent to it; the estimate is the region of
maximum posterior (Algorithm 5, line 10).

The region prior ``P(w_user in Omega_n)`` of eq. 6.5 is, by default, the region's volume under the
weight prior: under a uniform weight prior the probability of a region is its share of the
prior's volume, estimated by the share of the pool's weights that fall in it, ``|{m : opt[m] =
n}| / M`` (the pool's weights are prior draws; a candidate file's own weights add one per
candidate). ``uniform`` gives every region with a weight the same prior (the thesis' choice), so
that a tiny region weighs as much as a large one.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic.candidates import Pool

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
REGION_PRIORS = ("volume", "uniform")


def _grouped(pool: Pool) -> tuple[IntArray, IntArray, IntArray]:
    """Weights sorted by region: (order, start of each region's run, the regions present)."""
    order = np.argsort(pool.opt, kind="stable")
    regions, starts = np.unique(pool.opt[order], return_index=True)
    return order, starts.astype(np.int64), regions.astype(np.int64)


def _relation_by_region(values: FloatArray, order: IntArray, starts: IntArray) -> FloatArray:
    """Per region (rows) and column of ``values`` (M x k, ``h . w`` per weight): +1 all <= 0, -1 all > 0, 0 cut."""
    v = values[order]
    hi = np.maximum.reduceat(v, starts, axis=0)
    lo = np.minimum.reduceat(v, starts, axis=0)
    return np.asarray(np.where(hi <= 1e-12, 1.0, np.where(lo > 1e-12, -1.0, 0.0)), dtype=np.float64)


def region_relation(pool: Pool, h: FloatArray) -> FloatArray:
    """For each candidate region and each row of ``h`` (k x D): +1 inside ``h . w <= 0``, -1 outside, 0 cut.

    Candidates with no weight of their own are marked 0 (nothing is known about them).
    """
    order, starts, regions = _grouped(pool)
    out = np.zeros((pool.n, h.shape[0]))
    if h.shape[0] and pool.weights.shape[0]:
        out[regions] = _relation_by_region(pool.weights @ h.T, order, starts)
    return out


def likelihood(relation: FloatArray, p: float) -> FloatArray:
    """Eq. 6.3 from the relation matrix: p inside, 1 - p outside, 1/2 when cut."""
    return np.asarray(np.where(relation > 0, p, np.where(relation < 0, 1.0 - p, 0.5)), dtype=np.float64)


def region_prior(pool: Pool, kind: str = "volume") -> FloatArray:
    """``P(w_user in Omega_n)`` per candidate: its share of the pool's weights, or uniform over regions with one."""
    counts = np.bincount(pool.opt, minlength=pool.n).astype(np.float64)
    if kind == "uniform":
        counts = (counts > 0).astype(np.float64)
    elif kind != "volume":
        raise InvalidInput("region_prior", "one of " + ", ".join(REGION_PRIORS), kind)
    return np.asarray(counts / counts.sum(), dtype=np.float64)


def region_posterior(pool: Pool, h: FloatArray, p: float, prior: str = "volume") -> FloatArray:
    """``P(w_user in Omega_n | U)`` for every candidate n (eq. 6.5); regions without weights get 0."""
    pi = region_prior(pool, prior)
    has = pi > 0
    with np.errstate(divide="ignore"):
        logq = np.log(pi)
        if h.shape[0]:  # p = 1: a region wholly outside gets log 0
            logq = logq + np.log(likelihood(region_relation(pool, h), p)).sum(axis=1)
    q = np.exp(logq - logq[has].max())
    return np.asarray(np.where(has, q, 0.0) / q[has].sum(), dtype=np.float64)


def expected_left(pool: Pool, posterior: FloatArray, current: int, p: float) -> FloatArray:
    """``E[sum_n q_n]`` after the query (current, j) for every j; inf where j is no region or equivalent to current.

    For the query (current, j) let ``L_n`` be region n's likelihood of "current preferred";
    the user says so with probability ``m = sum_n pi_n L_n`` and the measure left is
    ``m^2 + (1 - m)^2`` in expectation (the normalized posterior times each answer's likelihood).
    """
    order, starts, regions = _grouped(pool)
    rel = _relation_by_region(pool.costs[:, current][:, None] - pool.costs, order, starts)  # c(current) - c(j)
    m = posterior[regions] @ likelihood(rel, p)
    left = m**2 + (1.0 - m) ** 2
    eligible = np.zeros(pool.n, dtype=bool)
    eligible[regions] = True
    eligible[pool.equivalent[current]] = False  # the current path and its near-duplicates
    return np.asarray(np.where(eligible, left, np.inf), dtype=np.float64)


def greedy_new_path(pool: Pool, posterior: FloatArray, current: int, p: float) -> int | None:
    """Eq. 6.10 with the current path kept: the j minimizing :func:`expected_left` (None: no other region)."""
    left = expected_left(pool, posterior, current, p)
    j = int(np.argmin(left))
    return j if np.isfinite(left[j]) else None


def region_weight(pool: Pool, region: int) -> FloatArray:
    """A representative weight of a region: the mean of its weights (in the region's hull), projected on the prior.

    The projection only acts on the unit sphere, where the mean of unit vectors is shorter than 1.
    """
    members = pool.weights[pool.opt == region]
    return pool.prior.project(members.mean(axis=0) if len(members) else pool.weights[0])
