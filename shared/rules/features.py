"""The sparse edge x constraint feature matrix ``Phi`` and the weight bounds.

Edge cost for weights ``w`` (thesis 4.1-4.3, 5.1): ``c(e) = t(e) + Phi[e] . w`` seconds, and a
path's features are the sum over its edges, ``phi(P) = sum_{e in P} Phi[e]``. Each edge is
checked at K points (fractions 1/K .. 1 of its motion, so consecutive edges of a path never
check the same point twice); a point is *in* a polygon when it lies inside or on its boundary.
Per constraint, a point *violates* when it is in the polygon and

* enter: always;
* speeding: the edge's top speed exceeds the limit;
* against / follow: the motion tangent is more than 135 / at most 45 degrees from the lane
  direction (perpendicular crossings are neither).

``mode`` chooses the entry: ``count`` — 1 if any point violates (thesis 4.2.1,
``phi_i = |E(P) & E_i|``); ``time`` — seconds spent violating, ``t(e) * (violating points)/K``
(thesis 7.4, 9.1); ``length`` — metres, likewise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
import shapely
from shapely.geometry import Polygon

from shared.errors import InvalidInput
from shared.lattice.graph import MotionGraph
from shared.rules.constraints import Constraint, ConstraintKind, constraints_of
from shared.rules.measure import DEFAULT_MODE, MODES, FeatureMode
from shared.rules.model import Spec

_COS45 = math.cos(math.pi / 4)
_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class FeatureMatrix:
    """``Phi`` (edges x constraints, CSR) with the constraints and their weight bounds ``[l, u]``."""

    phi: sp.csr_matrix
    constraints: tuple[Constraint, ...]
    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    mode: str

    @property
    def dim(self) -> int:
        return int(self.phi.shape[1])

    @property
    def signs(self) -> npt.NDArray[np.int64]:
        return np.array([c.sign for c in self.constraints], dtype=np.int64)

    def edge_violation(self) -> npt.NDArray[np.float64]:
        """Per constraint, the median positive ``Phi[e, i]`` of the edges violating it: what one edge
        typically adds (1 for ``count``, seconds or metres otherwise); 1 for a constraint without edges."""
        csc = self.phi.tocsc()
        out = np.ones(self.dim)
        for i in range(self.dim):
            col = csc.data[csc.indptr[i] : csc.indptr[i + 1]]
            col = col[col > 0]
            if col.size:
                out[i] = float(np.median(col))
        return out

    def initial_weights(self) -> npt.NDArray[np.float64]:
        """``w0`` of thesis 5.2.2: penalties at their upper, rewards at their lower bound."""
        return np.where(self.signs > 0, self.upper, self.lower)

    def edge_costs(self, duration: npt.NDArray[np.float64], w: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``c(e) = t(e) + Phi[e] . w`` for every edge (seconds)."""
        return np.asarray(duration + self.phi @ w, dtype=np.float64)


def _violations(
    c: Constraint, inside: npt.NDArray[np.bool_], tangent: npt.NDArray[np.float64], top_speed: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    if c.kind is ConstraintKind.ENTER:
        return inside
    if c.kind is ConstraintKind.SPEEDING:
        assert c.max_speed is not None
        return inside & (top_speed[:, None] > c.max_speed + _TOL)
    assert c.direction is not None
    cos = np.cos(tangent - math.atan2(c.direction[1], c.direction[0]))
    with np.errstate(invalid="ignore"):
        if c.kind is ConstraintKind.FOLLOW:
            return inside & (cos >= _COS45 - _TOL)
        return inside & (cos <= -_COS45 + _TOL)


def edge_source_xy(graph: MotionGraph) -> npt.NDArray[np.float64]:
    """(E, 2) map-frame position of every edge's source state, metres."""
    return graph.position_xy[graph.state_position(graph.edge_src)]


def constraint_column(
    graph: MotionGraph, c: Constraint, mode: FeatureMode, src_xy: npt.NDArray[np.float64] | None = None
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Edge ids and feature values of one constraint (only edges near its polygon are sampled).

    ``src_xy`` is :func:`edge_source_xy` of the graph, passed in when many constraints are mapped.
    """
    prims = graph.primitives
    if prims is None:
        raise InvalidInput("graph", "a lattice or roadmap graph with geometry (abstract graphs take Phi directly)")
    if c.polygon.is_empty:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    reach = float(np.abs(prims.sample_xy).max()) + _TOL
    minx, miny, maxx, maxy = c.polygon.bounds
    xy = edge_source_xy(graph) if src_xy is None else src_xy
    sx, sy = xy[:, 0], xy[:, 1]
    near = np.nonzero((sx >= minx - reach) & (sx <= maxx + reach) & (sy >= miny - reach) & (sy <= maxy + reach))[0]
    if near.size == 0:
        return near.astype(np.int64), np.zeros(0)
    p = graph.edge_primitive[near]
    px = sx[near, None] + prims.sample_xy[p, :, 0]
    py = sy[near, None] + prims.sample_xy[p, :, 1]
    shapely.prepare(c.polygon)
    inside = shapely.intersects_xy(c.polygon, px, py)
    hit = _violations(c, np.asarray(inside, dtype=np.bool_), prims.sample_tangent[p], prims.max_speed[p])
    frac = hit.mean(axis=1)
    keep = frac > 0
    edges = near[keep].astype(np.int64)
    if mode == "count":
        values = np.ones(edges.size)
    elif mode == "time":
        values = graph.edge_duration[edges] * frac[keep]
    else:
        values = prims.length[p[keep]] * frac[keep]
    positive = values > 0  # e.g. turning in place has no length
    return edges[positive], values[positive]


def weight_bounds(
    phi: sp.csr_matrix, duration: npt.NDArray[np.float64], signs: npt.NDArray[np.int64], eps: float = 1e-3
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Bounds ``l <= w <= u`` of thesis 5.2.2, generalised to overlapping rules and time features.

    Penalty ``i``: ``l_i = 0``, ``u_i = sum_e t(e) / min_{e in E_i} Phi[e, i]`` (for count
    features exactly the thesis' summed traversal time), so one violation outweighs any
    compliant path. Reward ``i``: ``u_i = 0``, ``l_i = -(1 - eps) min_{e in E_i} t(e) /
    (Phi[e, i] k(e))`` with ``k(e)`` the number of reward constraints on ``e``; with one reward
    per edge and count features this is the thesis' ``-(1 - eps) t_i^min``, and in general
    ``t(e) + sum_i Phi[e, i] l_i >= eps t(e) > 0``, so no edge cost is ever negative.
    """
    d = phi.shape[1]
    lower, upper = np.zeros(d), np.zeros(d)
    total = float(duration.sum())
    coo = phi.tocoo()
    rows, cols, vals = coo.row, coo.col, coo.data
    reward_entry = signs[cols] < 0
    k = np.bincount(rows[reward_entry], minlength=phi.shape[0])
    for i in range(d):
        m = cols == i
        if not m.any():
            upper[i] = total if signs[i] > 0 else 0.0
            lower[i] = 0.0 if signs[i] > 0 else -(1.0 - eps) * float(duration.min(initial=1.0))
            continue
        if signs[i] > 0:
            upper[i] = total / float(vals[m].min())
        else:
            lower[i] = -(1.0 - eps) * float((duration[rows[m]] / (vals[m] * k[rows[m]])).min())
    return lower, upper


def feature_matrix(
    graph: MotionGraph, spec: Spec, mode: FeatureMode = DEFAULT_MODE, eps: float = 1e-3
) -> FeatureMatrix:
    """Map a specification onto a lattice or roadmap graph: ``Phi`` plus bounds."""
    if mode not in MODES:
        raise InvalidInput("mode", "one of " + ", ".join(MODES), mode)
    cons = constraints_of(spec)
    rows, cols, vals = [], [], []
    src_xy = edge_source_xy(graph) if cons else None
    for c in cons:
        e, v = constraint_column(graph, c, mode, src_xy)
        rows.append(e)
        cols.append(np.full(e.size, c.index, dtype=np.int64))
        vals.append(v)
    phi = sp.csr_matrix(
        (
            np.concatenate(vals) if vals else np.zeros(0),
            (
                np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64),
                np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64),
            ),
        ),
        shape=(graph.n_edges, len(cons)),
    )
    signs = np.array([c.sign for c in cons], dtype=np.int64)
    lower, upper = weight_bounds(phi, graph.edge_duration, signs, eps)
    return FeatureMatrix(phi, cons, lower, upper, mode)


def explicit_feature_matrix(
    phi: npt.ArrayLike, signs: npt.ArrayLike, duration: npt.NDArray[np.float64], eps: float = 1e-3
) -> FeatureMatrix:
    """A feature matrix given directly (abstract graphs, the thesis' examples)."""
    m = sp.csr_matrix(np.asarray(phi, dtype=np.float64)) if not sp.issparse(phi) else sp.csr_matrix(phi)
    s = np.asarray(signs, dtype=np.int64)
    if m.shape[0] != duration.shape[0] or s.shape != (m.shape[1],):
        raise InvalidInput("phi", f"a matrix of {duration.shape[0]} edge rows and one sign per column")
    lower, upper = weight_bounds(m, duration, s, eps)

    cons = tuple(
        Constraint(i, f"c{i + 1}", ConstraintKind.ENTER if s[i] > 0 else ConstraintKind.FOLLOW, Polygon())
        for i in range(m.shape[1])
    )
    return FeatureMatrix(m, cons, lower, upper, "count")
