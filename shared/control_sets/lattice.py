"""The state lattice of a map built from a control set ``(E, w)`` (thesis 3.1.2, 8.1).

Every chosen connection ``b`` with its trajectory ``T_b`` (the member optimal for ``w``, eq.
8.2) gives four motion primitives, one per quarter turn ``r``: from heading ``p + 2r`` and speed
``v`` to the rotated end state. A primitive is an edge at a lattice position when its end
position is a free lattice node and every point of its swept path (65 points along the curve)
is free in the map inflated by the robot's footprint, as for the fixed lattice
(:mod:`shared.lattice.build`). The result is a :class:`~shared.lattice.graph.MotionGraph` like
any other: its edge durations are the trajectories' travel times, so the rule features
(:func:`shared.rules.features.feature_matrix`) and every planner and learner run on it
unchanged; alongside it come each edge's motion features for the style's own cost ``phi . w``.

The swept-path checks depend only on (path shape, rotation), so a :class:`LatticeBuilder`
keeps them per map and builds the lattice of another weight or connection set from them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from shared.control_sets.neighbourhood import N_HEADINGS, rotate_cells
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import InvalidInput
from shared.lattice.graph import MotionGraph
from shared.lattice.primitives import TRAJECTORY, Geometry, PrimitiveTable, primitive_table
from shared.maps.grid import OccupancyGrid

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
_SWEPT = 65  # points of a path checked against the map


@dataclass(frozen=True, eq=False)
class StyleLattice:
    """A lattice of a control set: the graph, each edge's motion features, and each primitive's origin.

    Primitive ``p`` (``graph.edge_primitive``) is connection ``connection[p]`` with member
    ``member[p]`` rotated by ``rotation[p]`` quarter turns.
    """

    graph: MotionGraph
    features: FloatArray  # (E, 3) normalised motion features (time, lon, lat) of every edge
    peaks: FloatArray  # (E, 2) m/s^2 peak accelerations of every edge
    connection: IntArray
    member: IntArray
    rotation: IntArray
    library: TrajectoryLibrary

    def edge_costs(self, w: npt.ArrayLike) -> FloatArray:
        """``c(e) = phi(T_e) . w`` (eq. 8.1) for every edge."""
        return np.asarray(self.features @ np.asarray(w, dtype=np.float64), dtype=np.float64)

    def path_features(self, edges: npt.ArrayLike) -> FloatArray:
        """Eq. 8.3: ``[sum time, sum lon, sum lat, max peak_lon, max peak_lat]`` of a path's edges."""
        e = np.asarray(edges, dtype=np.int64)
        if e.size == 0:
            return np.zeros(5)
        return np.concatenate([self.features[e].sum(axis=0), self.peaks[e].max(axis=0)])


class Primitives(NamedTuple):
    """Motion primitives of a control set, one entry each: connection, member, quarter turns, start and
    end offsets (heading * n_speeds + speed level) and the (shape, rotation) key of its swept path."""

    connection: IntArray
    member: IntArray
    rotation: IntArray
    start_offset: IntArray
    end_offset: IntArray
    key: IntArray


class LatticeBuilder:
    """Builds the lattices of one map for any control set of one trajectory library (module docstring)."""

    def __init__(self, grid: OccupancyGrid, library: TrajectoryLibrary, *, footprint_radius_m: float = 0.3) -> None:
        nb = library.neighbourhood
        step = nb.step_m
        self.grid, self.library = grid, library
        self._blocked = grid.inflated_blocked_mask(footprint_radius_m)
        ni, nj = int(grid.width_m // step), int(grid.height_m // step)
        if ni == 0 or nj == 0:
            raise InvalidInput(
                "neighbourhood.step_m", f"a cell smaller than the map ({grid.width_m} x {grid.height_m} m)", step
            )
        self.node_origin = (grid.origin[0] + 0.5 * step, grid.origin[1] + 0.5 * step)
        ii, jj = np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij")
        free = self._free(
            np.asarray(self.node_origin[0] + ii * step, dtype=np.float64),
            np.asarray(self.node_origin[1] + jj * step, dtype=np.float64),
        )
        self.pos_i, self.pos_j = (a.astype(np.int64) for a in np.nonzero(free))
        self.lookup = np.full((ni, nj), -1, dtype=np.int32)
        self.lookup[self.pos_i, self.pos_j] = np.arange(self.pos_i.size, dtype=np.int32)
        self.pos_xy = np.stack([self.node_origin[0] + self.pos_i * step, self.node_origin[1] + self.pos_j * step], 1)
        self._end: dict[int, npt.NDArray[np.int32]] = {}  # (shape * 4 + r) -> end position or -1 per position

    @property
    def blocked(self) -> BoolArray:
        """The map's cells a robot centre may not enter (obstacles inflated by the footprint)."""
        return self._blocked

    @property
    def n_positions(self) -> int:
        return int(self.pos_i.size)

    def _free(self, x: FloatArray, y: FloatArray) -> BoolArray:
        row, col = self.grid.world_to_cell(x, y)
        inside = (row >= 0) & (row < self.grid.rows) & (col >= 0) & (col < self.grid.cols)
        out = np.zeros(np.shape(x), dtype=np.bool_)
        out[inside] = ~self._blocked[row[inside], col[inside]]
        return out

    def swept(self, key: IntArray) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:
        """Of (shape, rotation) keys ``shape * 4 + r``: the swept points ``(x, y)`` (K, 65) in metres
        relative to the start position, and the end position's offset ``(dx, dy)`` in lattice cells."""
        shapes = self.library.shapes
        s, r = key // 4, key % 4
        pts = shapes.points[s][:, :: (shapes.points.shape[1] - 1) // (_SWEPT - 1)]  # (K, 65, 2)
        x, y = _rotate_xy(pts[..., 0], pts[..., 1], r[:, None])
        end = np.rint(pts[:, -1] / self.library.neighbourhood.step_m).astype(np.int64)
        dx, dy = rotate_cells(end[:, 0], end[:, 1], r)
        return x, y, np.asarray(dx, dtype=np.int64), np.asarray(dy, dtype=np.int64)

    def _ensure(self, keys: IntArray) -> None:
        """Swept-path checks of (shape, rotation) keys not yet cached, in memory-bounded batches."""
        todo = np.array(sorted({int(k) for k in keys} - self._end.keys()), dtype=np.int64)
        batch = max(1, 2_000_000 // max(1, self.n_positions * _SWEPT))
        ni, nj = self.lookup.shape
        for c in range(0, todo.size, batch):
            key = todo[c : c + batch]
            x, y, dx, dy = self.swept(key)
            ti, tj = self.pos_i[None, :] + dx[:, None], self.pos_j[None, :] + dy[:, None]
            ok = (ti >= 0) & (ti < ni) & (tj >= 0) & (tj < nj)
            target = np.full(ok.shape, -1, dtype=np.int32)
            target[ok] = self.lookup[ti[ok], tj[ok]]
            swept = self._free(
                self.pos_xy[None, :, 0, None] + x[:, None, :], self.pos_xy[None, :, 1, None] + y[:, None, :]
            )
            target[~swept.all(axis=2)] = -1
            for k, row in zip(key.tolist(), target, strict=True):
                self._end[k] = row

    def primitives(self, chosen: npt.ArrayLike, member: npt.ArrayLike) -> Primitives:
        """The motion primitives of a control set: four rotations of each chosen connection, sorted by
        start offset (heading * n_speeds + speed level), in the order of the lattice's primitive ids."""
        lib = self.library
        ch = np.asarray(chosen, dtype=np.bool_)
        mem = np.asarray(member, dtype=np.int64)
        if ch.shape != (lib.connections.count,) or mem.shape != ch.shape:
            raise InvalidInput("control_set", f"one flag and one member per connection ({lib.connections.count})")
        b = np.nonzero(ch)[0]
        if b.size == 0:
            raise InvalidInput("control_set", "at least one connection")
        m = mem[b]
        if bool(((m < 0) | (m >= lib.family.size)).any()) or not bool(lib.feasible[b, m].all()):
            raise InvalidInput("control_set.members", "a feasible family member for every chosen connection")
        conns = lib.connections
        n_s = lib.neighbourhood.n_speeds
        pb, pr = np.repeat(b, 4), np.tile(np.arange(4), b.size)
        pm = np.repeat(m, 4)
        start_off = (conns.start_heading[pb] + 2 * pr) * n_s + conns.start_speed[pb]
        order = np.argsort(start_off, kind="stable")
        pb, pr, pm, start_off = pb[order], pr[order], pm[order], start_off[order]
        if pb.size > np.iinfo(np.int16).max:
            raise InvalidInput("control_set", f"at most {np.iinfo(np.int16).max // 4} connections", b.size)
        end_off = ((conns.end_heading[pb] + 2 * pr) % N_HEADINGS) * n_s + conns.end_speed[pb]
        return Primitives(pb, pm, pr, start_off, end_off, lib.shape[pb, pm] * 4 + pr)

    def build(
        self, chosen: npt.ArrayLike, member: npt.ArrayLike, *, with_primitives: bool = False, feature_samples: int = 4
    ) -> StyleLattice:
        """The lattice of connections ``chosen`` (B bools) with trajectories ``member`` (B member ids).

        ``with_primitives`` attaches a :class:`PrimitiveTable` (geometry and rule sample points per
        primitive), which :func:`shared.rules.features.feature_matrix` needs.
        """
        lib = self.library
        nb = lib.neighbourhood
        n_s = nb.n_speeds
        pb, pm, pr, start_off, end_off, key = self.primitives(chosen, member)
        self._ensure(key)
        ends = np.stack([self._end[int(k)] for k in key], axis=1)  # (positions, P)
        pos, prim = np.nonzero(ends >= 0)
        hs = N_HEADINGS * n_s
        src = pos * hs + start_off[prim]
        dst = ends[pos, prim].astype(np.int64) * hs + end_off[prim]
        n_states = self.n_positions * hs
        indptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n_states))]).astype(np.int64)
        table = self._table(pb, pm, pr, key, feature_samples) if with_primitives else None
        graph = MotionGraph(
            kind="lattice",
            n_headings=N_HEADINGS,
            n_speeds=n_s,
            speeds_mps=nb.speeds_mps,
            step_m=nb.step_m,
            node_origin=self.node_origin,
            position_xy=self.pos_xy,
            position_lookup=self.lookup,
            indptr=indptr,
            edge_src=src.astype(np.int32),
            edge_dst=dst.astype(np.int32),
            edge_duration=lib.raw[pb[prim], pm[prim], 0],
            edge_primitive=prim.astype(np.int16),
            primitives=table,
        )
        return StyleLattice(graph, lib.features[pb[prim], pm[prim]], lib.peaks[pb[prim], pm[prim]], pb, pm, pr, lib)

    def _table(self, pb: IntArray, pm: IntArray, pr: IntArray, key: IntArray, samples: int) -> PrimitiveTable:
        lib = self.library
        conns, shapes, step = lib.connections, lib.shapes, lib.neighbourhood.step_m
        geoms: list[Geometry] = []
        index: dict[int, int] = {}
        sub = (shapes.points.shape[1] - 1) // (_SWEPT - 1)
        for k in key.tolist():
            if k in index:
                continue
            s, r = divmod(k, 4)
            x, y = _rotate_xy(shapes.points[s, ::sub, 0], shapes.points[s, ::sub, 1], r)
            end = np.rint(shapes.points[s, -1] / step).astype(np.int64)
            dx, dy = rotate_cells(end[0], end[1], r)
            index[k] = len(geoms)
            geoms.append(
                Geometry(
                    (int(dx), int(dy)),
                    np.stack([x, y], 1),
                    shapes.tangent[s, ::sub] + r * math.pi / 2,
                    float(shapes.length[s]),
                )
            )
        rows = [
            (
                int((conns.start_heading[b] + 2 * r) % N_HEADINGS),
                int(conns.start_speed[b]),
                int((conns.end_heading[b] + 2 * r) % N_HEADINGS),
                int(conns.end_speed[b]),
                TRAJECTORY,
                index[k],
                float(lib.raw[b, m, 0]),
                float(lib.top_speed[b, m]),
            )
            for b, m, r, k in zip(pb.tolist(), pm.tolist(), pr.tolist(), key.tolist(), strict=True)
        ]
        return primitive_table(rows, geoms, samples)


def _rotate_xy(x: FloatArray, y: FloatArray, quarter_turns: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    r = np.asarray(quarter_turns) % 4
    cos = np.choose(r, [1.0, 0.0, -1.0, 0.0])
    sin = np.choose(r, [0.0, 1.0, 0.0, -1.0])
    return cos * x - sin * y, sin * x + cos * y
