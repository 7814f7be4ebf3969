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

Where sampling misses a region (a candidate no pool weight is optimal for, e.g. a path added to
the pool after pre-sampling), linear programs decide it exactly under a box prior
(:class:`ExactRegion`): its region ``Omega_n = {w in [l, u] : (F[n] - F[m]) . w <= 0 for every
m not equivalent to n}`` is kept when it has an interior point, its relation to a hyperplane
``h . w <= 0`` is read from ``min`` and ``max`` of ``h . w`` over ``Omega_n`` (two LPs, cached on
the pool), and its volume share, of which no draw of the M landed in it, is the rule-of-succession
estimate ``1 / (M + 2)`` (the mean share under a uniform prior on it after M misses), below the
``1 / M`` of every region a draw hit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog

from shared.errors import InvalidInput
from shared.learning.feasible import FeasibleSetLP, LpOptimal
from shared.learning.probabilistic.candidates import Pool

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
REGION_PRIORS = ("volume", "uniform")
EXACT = "merr-exact-regions"  # the pool's memo key of its LP-decided regions


@dataclass
class ExactRegion:
    """A candidate's region decided by LPs: rows ``A = F[n] - F[others]`` (``A w <= 0``) in the box.

    ``centre`` is the centre of the largest ball inside the region in box-scaled coordinates
    (:func:`chebyshev_centre`); :meth:`span` is ``(min, max)`` of ``h . w`` over the region.
    """

    rows: FloatArray
    centre: FloatArray
    lp: FeasibleSetLP
    spans: dict[bytes, tuple[float, float]] = field(default_factory=dict)

    def span(self, h: FloatArray) -> tuple[float, float]:
        """``(min h . w, max h . w)`` over the region ``{w in box : A w <= 0}`` (two LPs, memoised by ``h``).

        Parameters
        ----------
        h : array (D,)
            A hyperplane normal, e.g. the feature difference ``phi^i - phi^j`` of one comparison.

        Returns
        -------
        tuple of float
            The two extremes; an LP that finds no optimum gives ``h . centre`` for its side.
        """
        key = np.round(h, 12).tobytes()
        if key not in self.spans:
            zero = np.zeros(self.rows.shape[0])
            lo, hi = self.lp.solve(h, self.rows, zero), self.lp.solve(-h, self.rows, zero)
            c = float(h @ self.centre)
            self.spans[key] = (
                lo.value if isinstance(lo, LpOptimal) else c,
                -hi.value if isinstance(hi, LpOptimal) else c,
            )
        return self.spans[key]

    def relation(self, h: FloatArray) -> float:
        """+1 when ``h . w <= 0`` on the whole region, -1 when ``h . w >= 0`` on it (the region's interior
        then lies in ``h . w > 0``), 0 when the hyperplane cuts its interior; up to 1e-9 of ``|h| |w|``."""
        lo, hi = self.span(h)
        tol = 1e-9 * max(1.0, float(np.abs(h) @ np.maximum(np.abs(self.lp.lower), np.abs(self.lp.upper))))
        return 1.0 if hi <= tol else (-1.0 if lo >= -tol else 0.0)


def chebyshev_centre(rows: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray | None:
    """An interior point of ``{w in [l, u] : rows . w <= 0}``, or None when it has no interior.

    In coordinates ``z = (w - l) / (u - l)`` of the free weights (``l < u``; fixed ones stay),
    ``max r`` subject to ``a_k . z + r |a_k| <= b_k`` and ``r <= z_i <= 1 - r``: the centre of the
    largest ball inside. A radius of at most 1e-9 (a lower-dimensional region) is no interior.
    """
    free = upper > lower
    side = np.where(free, upper - lower, 0.0)
    a = rows[:, free] * side[free]
    b = -(rows @ lower)  # rows . w = a . z + rows . l
    norm = np.linalg.norm(a, axis=1)
    if ((norm <= 1e-15) & (b < -1e-12)).any():
        return None  # a row the free weights cannot satisfy
    k = int(free.sum())
    eye = np.eye(k)
    a_ub = np.vstack(  # the rows; r - z_i <= 0; z_i + r <= 1
        [np.column_stack([a, norm]), np.column_stack([-eye, np.ones(k)]), np.column_stack([eye, np.ones(k)])]
    )
    b_ub = np.concatenate([b, np.zeros(k), np.ones(k)])
    res = linprog(np.append(np.zeros(k), -1.0), A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * (k + 1), method="highs")
    if res.status != 0 or res.x is None or float(res.x[k]) <= 1e-9:
        return None
    z = res.x[:k]
    w = lower.astype(np.float64).copy()
    w[free] = lower[free] + side[free] * z
    return w


def exact_regions(pool: Pool) -> dict[int, ExactRegion]:
    """The candidates no pool weight is optimal for whose regions have an interior (box priors only; cached)."""
    memo = pool.memo.get(EXACT)
    if isinstance(memo, dict):
        return memo
    out: dict[int, ExactRegion] = {}
    counts = np.bincount(pool.opt, minlength=pool.n)
    if pool.prior.kind == "box":
        for n in np.nonzero(counts == 0)[0]:
            twins = pool.equivalent[n]
            if (counts[twins] > 0).any():
                continue  # a near-duplicate of a region the draws found: that region
            rows = pool.features[n] - pool.features[~twins]
            centre = chebyshev_centre(rows, pool.lower, pool.upper)
            if centre is not None:
                out[int(n)] = ExactRegion(rows, centre, FeasibleSetLP(pool.lower, pool.upper))
    pool.memo[EXACT] = out
    return out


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

    Regions with weights are decided on them, the :func:`exact_regions` by LPs; other
    candidates with no weight of their own are marked 0 (nothing is known about them).
    """
    order, starts, regions = _grouped(pool)
    out = np.zeros((pool.n, h.shape[0]))
    if h.shape[0] and pool.weights.shape[0]:
        out[regions] = _relation_by_region(pool.weights @ h.T, order, starts)
    for n, region in exact_regions(pool).items():
        out[n] = [region.relation(row) for row in h]
    return out


def likelihood(relation: FloatArray, p: float) -> FloatArray:
    """Eq. 6.3 from the relation matrix: p inside, 1 - p outside, 1/2 when cut."""
    return np.asarray(np.where(relation > 0, p, np.where(relation < 0, 1.0 - p, 0.5)), dtype=np.float64)


def region_prior(pool: Pool, kind: str = "volume") -> FloatArray:
    """``P(w_user in Omega_n)`` per candidate: its share of the pool's weights (``1 / (M + 2)`` for an
    :func:`exact_regions` one), or uniform over the regions with a weight or an LP-found interior."""
    if kind not in REGION_PRIORS:
        raise InvalidInput("region_prior", "one of " + ", ".join(REGION_PRIORS), kind)
    m = pool.weights.shape[0]
    share = np.bincount(pool.opt, minlength=pool.n).astype(np.float64) / m
    exact = list(exact_regions(pool))
    share[exact] = 1.0 / (m + 2)
    if kind == "uniform":
        share = (share > 0).astype(np.float64)
    return np.asarray(share / share.sum(), dtype=np.float64)


def region_posterior(pool: Pool, h: FloatArray, p: float, prior: str = "volume") -> FloatArray:
    """``P(w_user in Omega_n | U)`` for every candidate n (eq. 6.5); 0 for a region of neither weights nor interior."""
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
    exact = exact_regions(pool)
    if exact:
        h = pool.features[current] - pool.features  # row j: c(current) - c(j) = h_j . w
        rel = np.vstack([rel, [[region.relation(row) for row in h] for region in exact.values()]])
        regions = np.concatenate([regions, np.fromiter(exact, dtype=np.int64)])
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


def weight_posterior(pool: Pool, posterior: FloatArray) -> FloatArray:
    """The region posterior spread evenly over each region's pool weights: ``pi_m = q_{opt[m]} / |Omega_{opt[m]}|``.

    ``|Omega_n|`` is the number of the pool's weights in region n; the mass of regions no weight
    lies in (:func:`exact_regions`) is left out and the rest renormalized. This is the posterior
    over weights the answerability guard (:mod:`.guard`) averages over.
    """
    counts = np.bincount(pool.opt, minlength=pool.n)
    pi = posterior[pool.opt] / counts[pool.opt]
    total = float(pi.sum())
    return np.asarray(pi / total if total > 0 else np.full(pi.size, 1.0 / pi.size), dtype=np.float64)


def region_weight(pool: Pool, region: int) -> FloatArray:
    """A representative weight of a region: the mean of its weights (in the region's hull), projected on the prior.

    The projection only acts on the unit sphere, where the mean of unit vectors is shorter than 1.
    A region no weight lies in is represented by its LP centre (:func:`exact_regions`).
    """
    members = pool.weights[pool.opt == region]
    if not len(members):
        exact = exact_regions(pool).get(region)
        return exact.centre.copy() if exact is not None else pool.prior.project(pool.weights[0])
    return pool.prior.project(members.mean(axis=0))
