"""Candidate sets and weight pools: the finite approximation every probabilistic strategy works on.

A :class:`Pool` holds N candidate paths (feature rows, costs ``c(P, w) = phi(P) . w``, eq. 7.1)
and M weights drawn from a :class:`~shared.learning.probabilistic.priors.Prior`, with the cost
matrix ``C[m, n] = W[m] . F[n]`` and each weight's optimal candidate ``opt[m] = argmin_n C[m, n]``
(eq. 7.2). The equivalence region of candidate n (thesis 6.2.1) is approximated by the weights
whose optimal candidate it is.

Equivalence (Definition 3: equal features, equal paths) is decided with a scale-aware tolerance:
candidates i and j are equivalent when ``max_k |F[i, k] - F[j, k]| / s_k <= tol``, where ``s_k`` is
feature k's range over the set (its largest magnitude when the range is 0, else 1) and ``tol``
defaults to :data:`TOLERANCE` = 1e-3. Under a weight of unit norm two such candidates differ in
cost by at most ``tol |s|_2``: a Boltzmann user (eq. 7.14) with ``beta |s|_2 <= 20`` tells them apart
with probability below 0.51, so a query of two of them is a coin flip by construction and no
strategy asks one. :func:`feature_keys` (exact up to 1e-6 rounding) only identifies a row for
book-keeping.

Candidate files may hold rewards (to maximize) instead of costs: they are negated on loading,
``c = -R``, so every strategy minimizes a cost, and the file's ``sense`` is kept for reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import numpy.typing as npt

from shared.errors import FormatError, InvalidInput
from shared.learning.probabilistic.priors import PRIORS, Prior

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
DECIMALS = 6
TOLERANCE = 1e-3
SENSES = ("cost", "reward")


def feature_keys(features: FloatArray) -> list[bytes]:
    """Hashable keys of feature rows rounded to 1e-6: the same row, for book-keeping (not equivalence)."""
    rounded = np.round(np.asarray(features, dtype=np.float64), DECIMALS) + 0.0  # +0.0 folds -0.0 into 0.0
    return [row.tobytes() for row in rounded]


def sample_box(lower: FloatArray, upper: FloatArray, n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` weights uniform in ``[lower, upper]`` (a coordinate with lower == upper is fixed)."""
    return rng.uniform(lower, upper, (n, lower.size))


def check_tolerance(tol: float) -> float:
    if not 0.0 <= tol < 1.0:
        raise InvalidInput("tolerance", "a relative equivalence tolerance in [0, 1)", tol)
    return float(tol)


def feature_scale(features: FloatArray) -> FloatArray:
    """``s_k``: the range of feature k over the rows; its largest magnitude when the range is 0; else 1."""
    f = np.asarray(features, dtype=np.float64)
    span = f.max(axis=0) - f.min(axis=0)
    mag = np.abs(f).max(axis=0)
    return np.asarray(np.where(span > 0, span, np.where(mag > 0, mag, 1.0)), dtype=np.float64)


def within(features: FloatArray, row: FloatArray, scale: FloatArray, tol: float) -> BoolArray:
    """Which rows of ``features`` are equivalent to ``row``: ``max_k |F[n, k] - row_k| / s_k <= tol``."""
    gap = np.abs(np.asarray(features, dtype=np.float64) - row) / scale
    return np.asarray(gap.max(axis=1) <= tol)


def distinct(features: FloatArray, tolerance: float = TOLERANCE) -> IntArray:
    """Indices of the rows kept when each row equivalent to an earlier kept one is dropped, in order.

    Equivalence is not transitive under a tolerance: a row is dropped when it is within the
    tolerance of a row already kept (greedy, first row first).
    """
    f = np.asarray(features, dtype=np.float64)
    seen: dict[bytes, int] = {}
    for i, key in enumerate(feature_keys(f)):
        seen.setdefault(key, i)
    first = np.array(sorted(seen.values()), dtype=np.int64)  # one row per exact key
    if tolerance == 0.0 or first.size < 2:
        return first
    scale = feature_scale(f)
    kept: list[int] = []
    for i in first:
        if not kept or not within(f[kept], f[i], scale, tolerance).any():
            kept.append(int(i))
    return np.array(kept, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class Pool:
    """Candidates ``F`` (N x D), prior weights ``W`` (M x D), costs ``C`` (M x N), ``opt`` (M,), the prior."""

    features: FloatArray
    weights: FloatArray
    prior: Prior
    tolerance: float
    costs: FloatArray
    opt: IntArray
    memo: dict[object, object] = field(default_factory=dict, repr=False)  # what strategies derive from the pool

    @property
    def n(self) -> int:
        return int(self.features.shape[0])

    @property
    def dim(self) -> int:
        return int(self.features.shape[1])

    @property
    def lower(self) -> FloatArray:
        return self.prior.lower

    @property
    def upper(self) -> FloatArray:
        return self.prior.upper

    @classmethod
    def build(cls, features: FloatArray, weights: FloatArray, lower: FloatArray, upper: FloatArray) -> Pool:
        """A pool under the uniform box prior ``[lower, upper]``."""
        return cls.over(features, weights, Prior.box(lower, upper))

    @classmethod
    def over(cls, features: FloatArray, weights: FloatArray, prior: Prior, tolerance: float = TOLERANCE) -> Pool:
        """A pool under ``prior``; a weight outside it is refused with its row index."""
        f = np.asarray(features, dtype=np.float64)
        w = np.asarray(weights, dtype=np.float64)
        if f.ndim != 2 or f.shape[0] < 2:
            raise InvalidInput("features", "an N x D array with N >= 2 candidates", f.shape)
        if w.ndim != 2 or w.shape[1] != f.shape[1] or w.shape[0] < 1:
            raise InvalidInput("weights", f"an M x {f.shape[1]} array with M >= 1", w.shape)
        if not (np.isfinite(f).all() and np.isfinite(w).all()):
            raise InvalidInput("features", "finite numbers")
        prior.check(w)
        costs = w @ f.T
        return cls(f, w, prior, check_tolerance(tolerance), costs, np.argmin(costs, axis=1))

    @cached_property
    def scale(self) -> FloatArray:
        return feature_scale(self.features)

    @cached_property
    def equivalent(self) -> BoolArray:
        """``E[i, j]``: candidates i and j are equivalent (module docstring); the diagonal is True."""
        gap = np.zeros((self.n, self.n))
        for k in range(self.dim):
            col = self.features[:, k] / self.scale[k]
            np.maximum(gap, np.abs(col[:, None] - col[None, :]), out=gap)
        return np.asarray(gap <= self.tolerance)

    def extended(self, features: FloatArray | None = None, weights: FloatArray | None = None) -> Pool:
        """The pool with more candidates (rows not equivalent to one held are added) and more weights."""
        f = self.features
        if features is not None and len(features):
            for row in np.asarray(features, dtype=np.float64):
                if not within(f, row, self.scale, self.tolerance).any():
                    f = np.vstack([f, row])
        w = self.weights if weights is None or not len(weights) else np.vstack([self.weights, weights])
        return Pool.over(f, w, self.prior, self.tolerance)

    def index_of(self, row: FloatArray) -> int:
        """The candidate equivalent to ``row`` (the nearest one); ``InvalidInput`` when none is."""
        r = np.asarray(row, dtype=np.float64)
        gap = (np.abs(self.features - r) / self.scale).max(axis=1)
        i = int(np.argmin(gap))
        if gap[i] > self.tolerance:
            raise InvalidInput("row", "the features of a candidate in the pool")
        return i

    def optimal(self, w: FloatArray) -> int:
        """``argmin_n F[n] . w`` over the candidates (the pool's optimal path for ``w``)."""
        return int(np.argmin(self.features @ np.asarray(w, dtype=np.float64)))


@dataclass(frozen=True, eq=False)
class CandidateFile:
    """A finite candidate set: ``features`` as costs (N x D; a reward file's are negated), optional ``weights``.

    ``weights[n]`` is a weight candidate n is optimal for; ``sense`` is what the file's features
    were (``cost`` or ``reward``); ``prior`` the weight prior (default: the box ``[0, 1]^D``).
    """

    features: FloatArray
    weights: FloatArray | None
    lower: FloatArray
    upper: FloatArray
    sense: str = "cost"
    prior_kind: str = "box"
    tolerance: float = TOLERANCE

    @property
    def prior(self) -> Prior:
        return Prior.named(self.prior_kind, self.lower, self.upper)

    def pool(self, rng: np.random.Generator, samples: int = 0) -> Pool:
        """The file's candidates with its weights, plus ``samples`` prior draws (1000 when 0 and no weights)."""
        draws = self.prior.sample(samples or (0 if self.weights is not None else 1000), rng)
        w = draws if self.weights is None else np.vstack([self.weights, draws])
        return Pool.over(self.features, w, self.prior, self.tolerance)


def _text(arrays: dict[str, npt.NDArray[np.generic]], name: str, choices: tuple[str, ...]) -> str | None:
    v = arrays.get(name)
    if v is None:
        return None
    if v.ndim != 0 or str(v) not in choices:
        raise InvalidInput(name, "one of " + ", ".join(choices) + " (a string)", v.tolist())
    return str(v)


def load_candidates(
    path: Path, *, sense: str | None = None, prior: str | None = None, tolerance: float = TOLERANCE
) -> CandidateFile:
    """Read and validate a candidate file (``.npz``); every refusal names the array and what was expected.

    Arrays: ``features`` (N x D; ``feature_set`` is read as a synonym), optional ``weights``
    (N x D, inside the prior), ``lower``/``upper`` (D,, the box prior; default ``[0, 1]^D``),
    ``sense`` (``"cost"``, the default, or ``"reward"``) and ``prior`` (``"box"``, ``"ball"`` or
    ``"sphere"``). The ``sense`` and ``prior`` arguments override the file's. Rows equivalent to
    an earlier one (module docstring, ``tolerance``) are dropped with their weights.
    """
    try:
        with np.load(path, allow_pickle=False) as doc:
            arrays = {k: np.asarray(doc[k]) for k in doc.files}
    except (OSError, ValueError) as exc:
        raise FormatError(str(path), "file", f"an .npz archive ({exc})") from exc
    if "features" not in arrays and "feature_set" in arrays:
        arrays["features"] = arrays["feature_set"]
    if "features" not in arrays:
        raise InvalidInput("features", "an array named features (N x D) in the archive", sorted(arrays))
    f = arrays["features"]
    if f.ndim != 2 or f.shape[0] < 2 or f.shape[1] < 1 or not np.issubdtype(f.dtype, np.number):
        raise InvalidInput("features", "a numeric N x D array with N >= 2", f.shape)
    f = f.astype(np.float64)
    if not np.isfinite(f).all():
        raise InvalidInput("features", "finite numbers")
    d = f.shape[1]
    the_sense = sense or _text(arrays, "sense", SENSES) or "cost"
    if the_sense not in SENSES:
        raise InvalidInput("sense", "one of " + ", ".join(SENSES), the_sense)
    kind = prior or _text(arrays, "prior", PRIORS) or "box"
    bounds = []
    for name, default in (("lower", 0.0), ("upper", 1.0)):
        b = arrays.get(name)
        if b is None:
            b = np.full(d, default)
        if b.shape != (d,) or not np.issubdtype(b.dtype, np.number) or not np.isfinite(b).all():
            raise InvalidInput(name, f"{d} finite numbers", b.shape)
        bounds.append(b.astype(np.float64))
    lo, hi = bounds
    if (lo > hi).any():
        raise InvalidInput("lower", "lower <= upper in every coordinate")
    the_prior = Prior.named(kind, lo, hi)
    w = arrays.get("weights")
    if w is not None:
        if w.shape != f.shape or not np.issubdtype(w.dtype, np.number) or not np.isfinite(w).all():
            raise InvalidInput("weights", f"finite numbers, one row per candidate ({f.shape[0]} x {d})", w.shape)
        w = the_prior.check(w.astype(np.float64), "weights")
    costs = -f if the_sense == "reward" else f
    keep = distinct(costs, check_tolerance(tolerance))
    return CandidateFile(costs[keep], None if w is None else w[keep], lo, hi, the_sense, kind, tolerance)


def save_candidates(
    path: Path, features: FloatArray, weights: FloatArray | None = None, **extra: FloatArray | str
) -> None:
    """Write a candidate file: ``features`` as given (rewards stay rewards), ``weights``, bounds, sense, prior."""
    arrays = {"features": features, **({"weights": weights} if weights is not None else {}), **extra}
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]
