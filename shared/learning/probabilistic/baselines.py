"""The query selections the thesis compares against, on the same pools and posterior samples.

With posterior samples ``w_s`` (S x D) and, for a pair (i, j), ``z_s = beta (c_i - c_j)`` the
scaled cost gap under ``w_s`` (``beta`` = 1 is the unscaled model of Sadigh et al.):

* maximum volume removal (Sadigh et al. 2017, thesis' MVR): the user model is
  ``f(i over j | w) = min(1, exp(-z))`` (their ``min(1, exp(I w . psi))`` with rewards
  ``psi = phi_i - phi_j``), an answer removes the volume ``E_s[1 - f(answer | w_s)]``, and the
  query maximizes the smaller of the two: ``min(E_s[1 - exp(-max(z_s, 0))],
  E_s[1 - exp(-max(-z_s, 0))])`` (their code sums over samples; the mean has the same maximizer).
  A pair of near-identical candidates removes almost nothing either way and scores about 0;
* information gain ("asking easy questions", Biyik et al. 2019, thesis' Entropy): with the
  logistic model ``P_s = P(i over j | w_s) = 1 / (1 + exp(z_s))``, maximize the mutual
  information of answer and weights, ``H(mean_s P_s) - mean_s H(P_s)`` (bits).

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

    With ``e = exp(-|z|)``: volume removal's removed volumes are ``1 - e`` on the side of the
    answer the sample finds unlikely and 0 on the other; the logistic ``P(i over j) = 1 / (1 + e)``
    when z <= 0, else ``e / (1 + e)``, and the entropy of that answer is
    ``softplus(z) - z (1 - P) = max(z, 0) + log1p(e) - z (1 - P)`` nats: one exponential and one
    logarithm per entry.
    """
    z = beta * (costs[:, chunk[:, 0]] - costs[:, chunk[:, 1]])
    e = np.exp(-np.abs(z))
    if kind == "volume":
        removed = 1.0 - e
        if_first = np.where(z > 0, removed, 0.0).mean(axis=0, dtype=np.float64)  # i preferred: removes w with z > 0
        if_second = np.where(z < 0, removed, 0.0).mean(axis=0, dtype=np.float64)
        return np.asarray(np.minimum(if_first, if_second), dtype=np.float64)
    inv = 1.0 / (1.0 + e)
    p_first = np.where(z <= 0, inv, e * inv)
    mean_first = p_first.mean(axis=0, dtype=np.float64)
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
    """Volume removed by the worse answer for each pair, ``min(1, exp(...))`` model (Sadigh et al. 2017)."""
    return _scored(samples, features, pairs, beta, "volume")


def information_gain(samples: FloatArray, features: FloatArray, pairs: IntArray, beta: float) -> FloatArray:
    """Mutual information of the answer and the weights for each pair, in bits (Biyik et al. 2019)."""
    return _scored(samples, features, pairs, beta, "entropy")
