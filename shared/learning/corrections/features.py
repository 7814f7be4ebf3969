"""Environment and motion features of learning from corrections (thesis 9.1, eqs. 9.1-9.5).

The *cost map* ``M`` is a grid of square cells over the map; a cell belongs to ``M`` when some
edge of the motion graph passes through it. For an edge ``e``:

* environment feature ``phi_j(e)``: metres of ``e``'s swept path inside cell ``mu_j`` (eq. 9.1),
  from the primitive's dense polyline (64 segments, each credited to the cell of its midpoint);
* motion feature ``eta_l(e) t(e)``: the edge's duration if ``e`` is an instance of motion
  primitive ``b_l``, else 0 (eq. 9.4). ``B`` is heading-invariant, as the thesis' control set:
  lattice primitives that differ only in their start heading share one ``b_l`` (key: kind, turn
  direction, start and end speed level).

Edge cost (eq. 9.1) ``c(e) = phi(e) . w + eta(e) . u`` with ``w >= 0`` per cell and ``u >= 1``
per primitive; a path's features are sums over its edges (eqs. 9.3, 9.4) and its cost is eq. 9.5.
Because every edge is an instance of exactly one primitive, ``sum_l eta_l(e) t(e) = t(e)``, so

    c(e) = t(e) + [phi(e), eta(e)] . [w, u - 1],

which is the planner's ``t(e) + Phi[e] . v`` (eq. 4.2) with ``Phi = [phi | eta]`` and
``v = [w, u - 1] >= 0``: every learner plans through the ordinary :class:`Planner` protocol,
and a planned path's ``phi`` is ``[phi(P), eta(P)]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from shared.errors import InvalidInput
from shared.lattice.graph import MotionGraph
from shared.lattice.primitives import KIND_NAMES, ROTATE
from shared.learning.corrections.costmap import CorrectionSizes, CostMap, planner_weights
from shared.rules.features import FeatureMatrix, edge_source_xy

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
__all__ = ["CorrectionFeatures", "CostMap", "correction_features", "motion_primitives", "planner_weights"]


@dataclass(frozen=True, eq=False)
class CorrectionFeatures(CorrectionSizes):
    """Per-edge environment features ``phi`` (E x |M|, metres) and motion primitive ids (E,)."""

    cost_map: CostMap
    env: sp.csr_matrix
    motion: IntArray
    motion_names: tuple[str, ...]
    duration: FloatArray

    def matrix(self) -> FeatureMatrix:
        """``Phi = [phi | eta]`` (edges x (|M| + |B|)) for the planner, weights ``v = [w, u - 1] >= 0``."""
        e = self.duration.shape[0]
        eta = sp.csr_matrix((self.duration, (np.arange(e), self.motion)), shape=(e, self.n_motions))
        phi = sp.hstack([self.env, eta], format="csr")
        return FeatureMatrix(phi, (), np.zeros(self.dim), np.full(self.dim, np.inf), "length")

    @classmethod
    def explicit(
        cls, env: npt.ArrayLike, motion: npt.ArrayLike, duration: FloatArray, cost_map: CostMap | None = None
    ) -> CorrectionFeatures:
        """Features given directly (abstract graphs in tests and the thesis-sized examples)."""
        m = sp.csr_matrix(np.asarray(env, dtype=np.float64)) if not sp.issparse(env) else sp.csr_matrix(env)
        mo = np.asarray(motion, dtype=np.int64)
        cmap = cost_map or CostMap.line(m.shape[1])
        if m.shape != (duration.shape[0], cmap.size) or mo.shape != duration.shape:
            raise InvalidInput("env", f"{duration.shape[0]} edge rows of {cmap.size} cells and one motion id per edge")
        if bool((m.data < 0).any()) or (mo.size and int(mo.min()) < 0):
            raise InvalidInput("env", "non-negative lengths and motion ids")
        n_motions = int(mo.max()) + 1 if mo.size else 1
        return cls(cmap, m, mo, tuple(f"b{i + 1}" for i in range(n_motions)), duration)


def motion_primitives(graph: MotionGraph) -> tuple[IntArray, tuple[str, ...]]:
    """Heading-invariant motion primitive ``b_l`` of every edge, and the names of ``B``."""
    prims = graph.primitives
    if prims is None:
        raise InvalidInput("graph", "a lattice or roadmap graph with primitives")
    turn = (prims.end_heading - prims.start_heading) % 8
    turn = np.where(turn == 7, -1, turn)
    keys = np.column_stack([prims.kind, turn, prims.start_speed, prims.end_speed])
    if graph.kind == "roadmap":  # a move's speed is its duration's only source
        keys = np.column_stack([prims.kind, np.round(prims.max_speed * 1000).astype(np.int64)])
    uniq, class_of = np.unique(keys, axis=0, return_inverse=True)
    speeds = graph.speeds_mps
    names = []
    for k in uniq:
        kind = KIND_NAMES[int(k[0])]
        if graph.kind == "roadmap":
            names.append(f"{kind} {k[1] / 1000:g} m/s")
            continue
        side = {1: " left", -1: " right"}.get(int(k[1]), "")
        if int(k[0]) == ROTATE:
            names.append(f"{kind}{side}")
        elif int(k[2]) == int(k[3]):
            names.append(f"{kind}{side} {speeds[int(k[2])]:g} m/s")
        else:
            names.append(f"{kind}{side} {speeds[int(k[2])]:g}->{speeds[int(k[3])]:g} m/s")
    return np.asarray(class_of.ravel()[graph.edge_primitive], dtype=np.int64), tuple(names)


def correction_features(graph: MotionGraph, cell_m: float) -> CorrectionFeatures:
    """Features of eq. 9.1 on a lattice or roadmap: cost map of ``cell_m`` m cells over the map.

    Each edge's swept path (the primitive's 65-point polyline placed at its source position) is cut
    into 64 segments; a segment's length is credited to the cell containing its midpoint. Cells
    no edge passes through are not in ``M``.
    """
    prims = graph.primitives
    if prims is None:
        raise InvalidInput("graph", "a lattice or roadmap graph with geometry")
    if not (np.isfinite(cell_m) and cell_m > 0):
        raise InvalidInput("cell_m", "a positive cell side in metres", cell_m)
    poly = np.stack([g.polyline for g in prims.geometries])  # (G, 65, 2)
    mids = 0.5 * (poly[:, 1:] + poly[:, :-1])
    seg = np.hypot(*np.moveaxis(np.diff(poly, axis=1), -1, 0))  # (G, 64)
    geom = prims.geometry[graph.edge_primitive]
    src = edge_source_xy(graph)
    lo = src.min(axis=0) - float(np.abs(poly).max()) - cell_m
    pts = src[:, None, :] + mids[geom]  # (E, 64, 2)
    col = np.floor((pts[..., 0] - lo[0]) / cell_m).astype(np.int64)
    row = np.floor((pts[..., 1] - lo[1]) / cell_m).astype(np.int64)
    shape = (int(row.max()) + 1, int(col.max()) + 1)
    length = seg[geom]
    keep = length > 0
    flat = row[keep] * shape[1] + col[keep]
    used, cell = np.unique(flat, return_inverse=True)
    edge = np.broadcast_to(np.arange(graph.n_edges)[:, None], keep.shape)[keep]
    env = sp.csr_matrix((length[keep], (edge, cell.ravel())), shape=(graph.n_edges, used.size))
    env.sum_duplicates()
    lookup = np.full(shape, -1, dtype=np.int64)
    rc = np.column_stack([used // shape[1], used % shape[1]]).astype(np.int64)
    lookup[rc[:, 0], rc[:, 1]] = np.arange(used.size)
    cost_map = CostMap((float(lo[0]), float(lo[1])), float(cell_m), shape, rc, lookup)
    motion, names = motion_primitives(graph)
    return CorrectionFeatures(cost_map, env, motion, names, graph.edge_duration)
