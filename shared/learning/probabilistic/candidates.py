"""Candidate sets and weight pools: the finite approximation every probabilistic strategy works on.

A :class:`Pool` holds N non-equivalent candidate paths (feature rows, Definition 3: equal
features means equivalent) and M weights drawn from the prior box, with the cost matrix
``C[m, n] = W[m] . F[n]`` (eq. 7.1) and each weight's optimal candidate
``opt[m] = argmin_n C[m, n]`` (eq. 7.2). The equivalence region of candidate n (thesis 6.2.1)
is approximated by the weights whose optimal candidate it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from shared.errors import FormatError, InvalidInput

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
DECIMALS = 6


def feature_keys(features: FloatArray) -> list[bytes]:
    """Hashable keys of feature rows rounded to 1e-6 (two paths with equal keys are equivalent)."""
    rounded = np.round(np.asarray(features, dtype=np.float64), DECIMALS) + 0.0  # +0.0 folds -0.0 into 0.0
    return [row.tobytes() for row in rounded]


def sample_box(lower: FloatArray, upper: FloatArray, n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` weights uniform in ``[lower, upper]`` (a coordinate with lower == upper is fixed)."""
    return rng.uniform(lower, upper, (n, lower.size))


@dataclass(frozen=True, eq=False)
class Pool:
    """Candidates ``F`` (N x D), prior weights ``W`` (M x D), costs ``C`` (M x N) and ``opt`` (M,)."""

    features: FloatArray
    weights: FloatArray
    lower: FloatArray
    upper: FloatArray
    costs: FloatArray
    opt: IntArray

    @property
    def n(self) -> int:
        return int(self.features.shape[0])

    @property
    def dim(self) -> int:
        return int(self.features.shape[1])

    @classmethod
    def build(cls, features: FloatArray, weights: FloatArray, lower: FloatArray, upper: FloatArray) -> Pool:
        f = np.asarray(features, dtype=np.float64)
        w = np.asarray(weights, dtype=np.float64)
        if f.ndim != 2 or f.shape[0] < 2:
            raise InvalidInput("features", "an N x D array with N >= 2 candidates", f.shape)
        if w.ndim != 2 or w.shape[1] != f.shape[1] or w.shape[0] < 1:
            raise InvalidInput("weights", f"an M x {f.shape[1]} array with M >= 1", w.shape)
        if not (np.isfinite(f).all() and np.isfinite(w).all()):
            raise InvalidInput("features", "finite numbers")
        costs = w @ f.T
        return cls(f, w, np.asarray(lower, float), np.asarray(upper, float), costs, np.argmin(costs, axis=1))

    def extended(self, features: FloatArray | None = None, weights: FloatArray | None = None) -> Pool:
        """The pool with more candidates (rows not equivalent to one held are added) and more weights."""
        f = self.features
        if features is not None and len(features):
            known = set(feature_keys(f))
            keep = []
            for row, key in zip(features, feature_keys(features), strict=True):
                if key not in known:
                    known.add(key)
                    keep.append(row)
            if keep:
                f = np.vstack([f, np.array(keep)])
        w = self.weights if weights is None or not len(weights) else np.vstack([self.weights, weights])
        return Pool.build(f, w, self.lower, self.upper)

    def index_of(self, row: FloatArray) -> int:
        """The candidate equivalent to ``row``; ``InvalidInput`` when none is."""
        key = feature_keys(np.asarray(row, dtype=np.float64)[None, :])[0]
        for i, k in enumerate(feature_keys(self.features)):
            if k == key:
                return i
        raise InvalidInput("row", "the features of a candidate in the pool")

    def optimal(self, w: FloatArray) -> int:
        """``argmin_n F[n] . w`` over the candidates (the pool's optimal path for ``w``)."""
        return int(np.argmin(self.features @ np.asarray(w, dtype=np.float64)))


def distinct(features: FloatArray) -> IntArray:
    """Indices of the first row of each equivalence class of feature rows, in order."""
    seen: dict[bytes, int] = {}
    for i, key in enumerate(feature_keys(features)):
        seen.setdefault(key, i)
    return np.array(sorted(seen.values()), dtype=np.int64)


@dataclass(frozen=True, eq=False)
class CandidateFile:
    """A finite candidate set from an ``.npz``: ``features`` (N x D), optional ``weights`` (N x D).

    Optional ``lower`` and ``upper`` (D,) bound the prior box; the default is ``[0, 1]^D``.
    """

    features: FloatArray
    weights: FloatArray | None
    lower: FloatArray
    upper: FloatArray

    def pool(self, rng: np.random.Generator, samples: int = 0) -> Pool:
        """The file's candidates with its weights, plus ``samples`` prior draws (all drawn when no weights)."""
        draws = sample_box(self.lower, self.upper, samples or (0 if self.weights is not None else 1000), rng)
        w = draws if self.weights is None else np.vstack([self.weights, draws])
        return Pool.build(self.features, w, self.lower, self.upper)


def load_candidates(path: Path) -> CandidateFile:
    """Read and validate a candidate file; every refusal names the array and what was expected."""
    try:
        with np.load(path, allow_pickle=False) as doc:
            arrays = {k: np.asarray(doc[k]) for k in doc.files}
    except (OSError, ValueError) as exc:
        raise FormatError(str(path), "file", f"an .npz archive ({exc})") from exc
    if "features" not in arrays:
        raise InvalidInput("features", "an array named features (N x D) in the archive", sorted(arrays))
    f = arrays["features"]
    if f.ndim != 2 or f.shape[0] < 2 or f.shape[1] < 1 or not np.issubdtype(f.dtype, np.number):
        raise InvalidInput("features", "a numeric N x D array with N >= 2", f.shape)
    f = f.astype(np.float64)
    if not np.isfinite(f).all():
        raise InvalidInput("features", "finite numbers")
    d = f.shape[1]
    w = arrays.get("weights")
    if w is not None:
        if w.shape != f.shape or not np.issubdtype(w.dtype, np.number) or not np.isfinite(w).all():
            raise InvalidInput("weights", f"finite numbers, one row per candidate ({f.shape[0]} x {d})", w.shape)
        w = w.astype(np.float64)
    bounds = []
    for name, default in (("lower", 0.0), ("upper", 1.0)):
        b = arrays.get(name)
        if b is None:
            b = np.full(d, default)
        if b.shape != (d,) or not np.isfinite(b.astype(np.float64)).all():
            raise InvalidInput(name, f"{d} finite numbers", b.shape)
        bounds.append(b.astype(np.float64))
    lo, hi = bounds
    if (lo > hi).any():
        raise InvalidInput("lower", "lower <= upper in every coordinate")
    keep = distinct(f)
    return CandidateFile(f[keep], None if w is None else w[keep], lo, hi)


def save_candidates(path: Path, features: FloatArray, weights: FloatArray | None = None, **bounds: FloatArray) -> None:
    arrays = {"features": features, **({"weights": weights} if weights is not None else {}), **bounds}
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]
