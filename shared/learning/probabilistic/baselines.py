"""The query selections the thesis compares against, on the same pools and posterior samples.

Both use the logistic user model ``P(i over j | w) = 1 / (1 + exp(beta (c_i - c_j)))`` and
posterior samples ``w_s`` (S x D):

* maximum volume removal (Sadigh et al. 2017, thesis' MVR): maximize
  ``min(E_s[1 - P(i over j | w_s)], E_s[1 - P(j over i | w_s)])``, the volume either answer removes;
* information gain ("asking easy questions", Biyik et al. 2019, thesis' Entropy): maximize the
  mutual information of answer and weights, ``H(mean_s P_s) - mean_s H(P_s)`` (bits).

Candidate pairs are scored in vectorized chunks; ``pairs`` is an (n, 2) index array.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
CHUNK = 1 << 19  # sample-pair entries per chunk (2 MiB of float32)
THREADS = 2


def all_pairs(n: int) -> IntArray:
    i, j = np.triu_indices(n, k=1)
    return np.column_stack([i, j]).astype(np.int64)


def pairs_with(current: int, n: int) -> IntArray:
    others = np.delete(np.arange(n, dtype=np.int64), current)
    return np.column_stack([np.full(others.size, current), others])


def _entropy_bits(p: FloatArray) -> FloatArray:
    q = np.clip(p, 1e-12, 1.0 - 1e-12)
    return np.asarray(-(q * np.log2(q) + (1.0 - q) * np.log2(1.0 - q)), dtype=np.float64)


def _chunk_scores(costs: npt.NDArray[np.float32], chunk: IntArray, beta: np.float32, kind: str) -> FloatArray:
    """Scores of one chunk of pairs from ``z = beta (c_i - c_j)`` (S x pairs, float32).

    With ``e = exp(-|z|)``: ``P(i over j) = 1 / (1 + e)`` when z <= 0, else ``e / (1 + e)``,
    and the entropy of that answer is ``softplus(z) - z (1 - P) = max(z, 0) + log1p(e) - z (1 - P)``
    nats: one exponential and one logarithm per entry.
    """
    z = beta * (costs[:, chunk[:, 0]] - costs[:, chunk[:, 1]])
    e = np.exp(-np.abs(z))
    inv = 1.0 / (1.0 + e)
    p_first = np.where(z <= 0, inv, e * inv)
    mean_first = p_first.mean(axis=0, dtype=np.float64)
    if kind == "volume":
        return np.asarray(np.minimum(1.0 - mean_first, mean_first), dtype=np.float64)
    h_each = (np.maximum(z, 0) + np.log1p(e) - z * (1.0 - p_first)).mean(axis=0, dtype=np.float64)
    return np.asarray(_entropy_bits(mean_first) - h_each / np.log(2.0), dtype=np.float64)


def _scored(samples: FloatArray, features: FloatArray, pairs: IntArray, beta: float, kind: str) -> FloatArray:
    """Chunks of pairs scored on two threads (numpy releases the GIL inside its loops)."""
    costs = (samples @ features.T).astype(np.float32)  # (S, N)
    step = max(1, CHUNK // max(1, samples.shape[0]))
    chunks = [pairs[a : a + step] for a in range(0, pairs.shape[0], step)]
    b = np.float32(beta)
    if len(chunks) == 1:
        return _chunk_scores(costs, chunks[0], b, kind)
    with ThreadPoolExecutor(max_workers=THREADS) as pool:
        parts = list(pool.map(lambda c: _chunk_scores(costs, c, b, kind), chunks))
    return np.concatenate(parts)


def volume_removal(samples: FloatArray, features: FloatArray, pairs: IntArray, beta: float) -> FloatArray:
    """Removed volume of the worse answer for each pair (Sadigh et al. 2017)."""
    return _scored(samples, features, pairs, beta, "volume")


def information_gain(samples: FloatArray, features: FloatArray, pairs: IntArray, beta: float) -> FloatArray:
    """Mutual information of the answer and the weights for each pair, in bits (Biyik et al. 2019)."""
    return _scored(samples, features, pairs, beta, "entropy")
