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
    """Greedy choice of linearly independent active rows."""
    chosen: list[int] = []
    for i in active:
        trial = g[[*chosen, int(i)]]
        if np.linalg.matrix_rank(trial, tol=1e-9) == len(chosen) + 1:
            chosen.append(int(i))
        if len(chosen) == g.shape[1]:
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


def adjacent_vertices(g: FloatArray, h: FloatArray, v: FloatArray) -> list[FloatArray]:
    """The vertices joined to vertex ``v`` by an edge (one pivot per row of its basis)."""
    d = v.shape[0]
    tol = _tol(h)
    basis = _basis(g, np.nonzero(h - g @ v <= tol)[0])
    if len(basis) < d:
        return []
    gb = g[basis]
    out: list[FloatArray] = []
    for j in range(d):
        rhs = np.zeros(d)
        rhs[j] = -1.0  # leave row j, keep the others of the basis active
        direction = np.asarray(np.linalg.solve(gb, rhs), dtype=np.float64)
        step = _ratio(g, h, v, direction)
        if np.isfinite(step) and step > tol:
            out.append(v + step * direction)
    return out
