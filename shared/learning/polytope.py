"""Vertices of the feasible polytope and their neighbours (for thesis Algorithm 2).

The polytope is ``G w <= h`` (bounds and learned rows together). A vertex has ``d`` linearly
independent active rows; moving off one of them while keeping the others active follows an
edge of the polytope to the next row that becomes active (the ratio test of a simplex pivot).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def stack(lower: FloatArray, upper: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``G w <= h`` from bounds ``l <= w <= u`` and rows ``a w <= b``."""
    d = lower.shape[0]
    eye = np.eye(d)
    return np.vstack([a, eye, -eye]), np.concatenate([b, upper, -lower])


def _tol(h: FloatArray) -> float:
    return 1e-7 * max(1.0, float(np.abs(h).max()))


def _ratio(g: FloatArray, h: FloatArray, w: FloatArray, direction: FloatArray) -> float:
    """Largest step t >= 0 with ``G (w + t dir) <= h``."""
    rate = g @ direction
    slack = h - g @ w
    moving = rate > 1e-12
    if not moving.any():
        return np.inf
    return float(max(0.0, np.min(slack[moving] / rate[moving])))


def _basis(g: FloatArray, active: npt.NDArray[np.int64]) -> list[int]:
    """Greedy choice of linearly independent active rows, in order.

    Row ``i`` joins when its component orthogonal to the rows chosen so far (Gram-Schmidt, with
    a second pass for accuracy) has norm above ``1e-9`` times its own: one ``O(d^2)`` projection
    per candidate instead of a rank (an SVD) of the growing matrix.
    """
    d = g.shape[1]
    chosen: list[int] = []
    q = np.empty((d, d))  # orthonormal rows spanning the chosen ones
    for i in active:
        row = g[int(i)]
        scale = float(np.linalg.norm(row))
        if scale == 0.0:
            continue
        k = len(chosen)
        r = row - q[:k].T @ (q[:k] @ row)
        r -= q[:k].T @ (q[:k] @ r)
        norm = float(np.linalg.norm(r))
        if norm > 1e-9 * scale:
            q[k] = r / norm
            chosen.append(int(i))
            if len(chosen) == d:
                break
    return chosen


def to_vertex(g: FloatArray, h: FloatArray, w: FloatArray, c: FloatArray | None = None) -> FloatArray:
    """Move a feasible point to a vertex, never increasing ``c . w`` (``c`` defaults to ``1``)."""
    d = w.shape[0]
    c = np.ones(d) if c is None else c
    tol = _tol(h)
    v = w.copy()
    for _ in range(2 * d + 2):
        active = np.nonzero(h - g @ v <= tol)[0]
        basis = _basis(g, active)
        if len(basis) == d:
            return v
        gb = g[basis] if basis else np.zeros((0, d))
        null = np.linalg.svd(gb)[2][len(basis) :] if basis else np.eye(d)
        direction = np.asarray(-null.T @ (null @ c), dtype=np.float64)
        if np.linalg.norm(direction) < 1e-12:
            direction = null[0]
        step = _ratio(g, h, v, direction)
        if not np.isfinite(step):
            direction = -direction
            step = _ratio(g, h, v, direction)
        v = v + step * direction
    return v


def vertex_basis(g: FloatArray, h: FloatArray, v: FloatArray) -> list[int]:
    """A basis of vertex ``v``: ``d`` linearly independent rows active at ``v`` (fewer if ``v`` is no vertex)."""
    return _basis(g, np.nonzero(h - g @ v <= _tol(h))[0])


def adjacent_vertices(
    g: FloatArray, h: FloatArray, v: FloatArray, basis: list[int] | None = None
) -> list[tuple[FloatArray, list[int]]]:
    """The vertices joined to vertex ``v`` by an edge, each with its basis (one pivot per basis row).

    Leaving basis row ``j`` while keeping the others active is the direction ``D e_j`` with
    ``D = -G_B^{-1}``; the step is the ratio test ``min_{r: G_r D e_j > 0} (h_r - G_r v) / G_r D e_j``
    and the blocking row ``r`` replaces ``j`` in the neighbour's basis (it is independent of
    the rows kept, since ``G_r D e_j != 0``), so no basis is searched for again. All ``d``
    directions and ratio tests are one solve and one matrix product. ``basis`` defaults to
    :func:`vertex_basis`.
    """
    d = v.shape[0]
    tol = _tol(h)
    basis = vertex_basis(g, h, v) if basis is None else basis
    if len(basis) < d:
        return []
    directions = np.asarray(np.linalg.solve(g[basis], -np.eye(d)), dtype=np.float64)  # column j leaves row j
    rate = g @ directions
    slack = h - g @ v
    moving = rate > 1e-12
    ratio = np.where(moving, slack[:, None] / np.where(moving, rate, 1.0), np.inf)
    entering = np.argmin(ratio, axis=0)
    steps = np.maximum(0.0, ratio[entering, np.arange(d)])
    out: list[tuple[FloatArray, list[int]]] = []
    for j in range(d):
        if np.isfinite(steps[j]) and steps[j] > tol:
            nb = list(basis)
            nb[j] = int(entering[j])
            out.append((v + steps[j] * directions[:, j], nb))
    return out
