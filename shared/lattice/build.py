"""Vectorized builders of the state lattice and the roadmap grid.

Lattice node ``(i, j)`` sits at ``(ox + (i + 1/2) step, oy + (j + 1/2) step)``. A node is a
position when the robot centre may stand there (the obstacle map inflated by the footprint
radius is free at it). A primitive from a position is an edge when its end node is a position
and every point of its swept path, sampled at most half a map cell apart, is free. Work is
one numpy pass per primitive *geometry* (24 for the lattice), never a Python loop per edge.
"""

from __future__ import annotations

import math
import time

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.lattice.config import GraphConfig, LatticeConfig, RoadmapConfig
from shared.lattice.graph import MotionGraph
from shared.lattice.primitives import PrimitiveTable, lattice_primitives, roadmap_primitives
from shared.maps.grid import OccupancyGrid

BoolArray = npt.NDArray[np.bool_]


def _free_at(
    grid: OccupancyGrid, blocked: BoolArray, x: npt.NDArray[np.float64], y: npt.NDArray[np.float64]
) -> BoolArray:
    row, col = grid.world_to_cell(x, y)
    inside = (row >= 0) & (row < grid.rows) & (col >= 0) & (col < grid.cols)
    out = np.zeros(x.shape, dtype=np.bool_)
    out[inside] = ~blocked[row[inside], col[inside]]
    return out


def _dense_indices(length: float, resolution: float, available: int) -> npt.NDArray[np.int64]:
    n = max(2, min(available, math.ceil(length / (0.5 * resolution)) + 1))
    return np.unique(np.linspace(0, available - 1, n).round().astype(np.int64))


def _assemble(
    kind: str,
    *,
    grid: OccupancyGrid,
    step: float,
    footprint: float,
    prims: PrimitiveTable,
    n_headings: int,
    n_speeds: int,
    speeds: tuple[float, ...],
    t0: float,
) -> MotionGraph:
    blocked = grid.inflated_blocked_mask(footprint)
    ni, nj = int(grid.width_m // step), int(grid.height_m // step)
    if ni == 0 or nj == 0:
        raise InvalidInput("step_m", f"a lattice step smaller than the map ({grid.width_m} x {grid.height_m} m)", step)
    node_origin = (grid.origin[0] + 0.5 * step, grid.origin[1] + 0.5 * step)
    ii, jj = np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij")
    nx_ = np.asarray(node_origin[0] + ii * step, dtype=np.float64)
    ny_ = np.asarray(node_origin[1] + jj * step, dtype=np.float64)
    free = _free_at(grid, blocked, nx_, ny_)
    pos_i, pos_j = np.nonzero(free)
    n_pos = pos_i.size
    lookup = np.full((ni, nj), -1, dtype=np.int32)
    lookup[pos_i, pos_j] = np.arange(n_pos, dtype=np.int32)
    pos_xy = np.stack([node_origin[0] + pos_i * step, node_origin[1] + pos_j * step], axis=1)

    # Valid source positions per geometry, with their end positions.
    valid: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]] = []
    for g in prims.geometries:
        di, dj = g.steps
        ti, tj = pos_i + di, pos_j + dj
        ok = (ti >= 0) & (ti < ni) & (tj >= 0) & (tj < nj)
        end = np.full(n_pos, -1, dtype=np.int64)
        end[ok] = lookup[ti[ok], tj[ok]]
        ok &= end >= 0
        if g.length > 0:
            pts = g.polyline[_dense_indices(g.length, grid.resolution, g.polyline.shape[0])]
            cand = np.nonzero(ok)[0]
            xs = pos_xy[cand, 0, None] + pts[None, :, 0]
            ys = pos_xy[cand, 1, None] + pts[None, :, 1]
            ok[cand] = _free_at(grid, blocked, xs, ys).all(axis=1)
        src = np.nonzero(ok)[0].astype(np.int64)
        valid.append((src, end[src]))

    hs = n_headings * n_speeds
    srcs, dsts, prim_ids = [], [], []
    for p in range(prims.count):
        src_pos, dst_pos = valid[int(prims.geometry[p])]
        srcs.append(src_pos * hs + prims.start_heading[p] * n_speeds + prims.start_speed[p])
        dsts.append(dst_pos * hs + prims.end_heading[p] * n_speeds + prims.end_speed[p])
        prim_ids.append(np.full(src_pos.size, p, dtype=np.int16))
    src_all = np.concatenate(srcs)
    order = np.argsort(src_all, kind="stable")
    src_sorted = src_all[order]
    prim_sorted = np.concatenate(prim_ids)[order]
    n_states = n_pos * hs
    indptr = np.concatenate([[0], np.cumsum(np.bincount(src_sorted, minlength=n_states))]).astype(np.int64)
    return MotionGraph(
        kind=kind,
        n_headings=n_headings,
        n_speeds=n_speeds,
        speeds_mps=speeds,
        step_m=step,
        node_origin=node_origin,
        position_xy=pos_xy,
        position_lookup=lookup,
        indptr=indptr,
        edge_src=src_sorted.astype(np.int32),
        edge_dst=np.concatenate(dsts)[order].astype(np.int32),
        edge_duration=prims.duration[prim_sorted],
        edge_primitive=prim_sorted,
        primitives=prims,
        build_seconds=time.perf_counter() - t0,
    )


def build_lattice(grid: OccupancyGrid, config: LatticeConfig | None = None) -> MotionGraph:
    """Build the state lattice (thesis 3.1.2, 8.3) of ``grid``.

    States are (x, y, heading h in 0..7, speed level s); edges are the collision-free
    primitives of :func:`shared.lattice.primitives.lattice_primitives` with duration in s.
    """
    cfg = config or LatticeConfig()
    t0 = time.perf_counter()
    prims = lattice_primitives(cfg)
    return _assemble(
        "lattice",
        grid=grid,
        step=cfg.step_m,
        footprint=cfg.footprint_radius_m,
        prims=prims,
        n_headings=8,
        n_speeds=len(cfg.speeds_mps),
        speeds=cfg.speeds_mps,
        t0=t0,
    )


def build_roadmap(grid: OccupancyGrid, config: RoadmapConfig | None = None) -> MotionGraph:
    """Build the 8-connected roadmap multigraph of thesis chapters 4-6 (one state per cell
    node, parallel edges per speed)."""
    cfg = config or RoadmapConfig()
    t0 = time.perf_counter()
    prims = roadmap_primitives(cfg)
    return _assemble(
        "roadmap",
        grid=grid,
        step=cfg.step_m,
        footprint=cfg.footprint_radius_m,
        prims=prims,
        n_headings=1,
        n_speeds=1,
        speeds=cfg.speeds_mps,
        t0=t0,
    )


def build_graph(grid: OccupancyGrid, config: GraphConfig) -> MotionGraph:
    """The motion graph a configuration asks for: :func:`build_lattice` or :func:`build_roadmap`."""
    if isinstance(config, LatticeConfig):
        return build_lattice(grid, config)
    return build_roadmap(grid, config)
