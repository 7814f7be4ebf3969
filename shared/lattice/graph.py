"""The motion graph: CSR arrays over states, shared by lattice, roadmap and abstract graphs.

State ``q = position * (H * S) + heading * S + speed`` for ``H`` headings and ``S`` speed
levels (``H = S = 1`` for the roadmap and for abstract graphs). Edges are sorted by source:
the out-edges of ``q`` are ``indptr[q]:indptr[q + 1]``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.lattice.primitives import PrimitiveTable

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MotionGraph:
    """A directed multigraph of robot states with traversal times ``t(e)`` in seconds."""

    kind: str
    n_headings: int
    n_speeds: int
    speeds_mps: tuple[float, ...]
    step_m: float
    node_origin: tuple[float, float]
    position_xy: FloatArray  # (Np, 2) metres
    position_lookup: npt.NDArray[np.int32]  # (ni, nj) -> position index or -1
    indptr: IntArray  # (N + 1,)
    edge_src: npt.NDArray[np.int32]
    edge_dst: npt.NDArray[np.int32]
    edge_duration: FloatArray
    edge_primitive: npt.NDArray[np.int16]
    primitives: PrimitiveTable | None
    build_seconds: float = 0.0

    @property
    def states_per_position(self) -> int:
        return self.n_headings * self.n_speeds

    @property
    def n_states(self) -> int:
        return int(self.indptr.shape[0] - 1)

    @property
    def n_edges(self) -> int:
        return int(self.edge_dst.shape[0])

    @property
    def nbytes(self) -> int:
        """Bytes held by the graph's arrays, the reverse index included (it is built on the first plan)."""
        arrays = (
            self.position_xy,
            self.position_lookup,
            self.indptr,
            self.edge_src,
            self.edge_dst,
            self.edge_duration,
            self.edge_primitive,
        )
        return int(sum(a.nbytes for a in arrays)) + 8 * (self.n_edges + self.n_states + 1)

    @functools.cached_property
    def reverse_index(self) -> tuple[IntArray, IntArray]:
        """In-edges of every state: edge ids sorted by destination and their CSR pointer (built once)."""
        rev_edge = np.argsort(self.edge_dst, kind="stable").astype(np.int64)
        in_degree = np.bincount(self.edge_dst, minlength=self.n_states)
        return rev_edge, np.concatenate([[0], np.cumsum(in_degree)]).astype(np.int64)

    def state_position(self, q: npt.ArrayLike) -> IntArray:
        return np.asarray(q, dtype=np.int64) // self.states_per_position

    def state_heading(self, q: npt.ArrayLike) -> IntArray:
        return (np.asarray(q, dtype=np.int64) // self.n_speeds) % self.n_headings

    def state_speed_level(self, q: npt.ArrayLike) -> IntArray:
        return np.asarray(q, dtype=np.int64) % self.n_speeds

    def state_xy(self, q: npt.ArrayLike) -> FloatArray:
        return self.position_xy[self.state_position(q)]

    def edge_max_speed(self) -> FloatArray:
        """Highest speed (m/s) reached on each edge; NaN for abstract graphs."""
        if self.primitives is None:
            return np.full(self.n_edges, np.nan)
        return self.primitives.max_speed[self.edge_primitive]

    def edge_length(self) -> FloatArray:
        """Path length of each edge in metres (NaN for abstract graphs)."""
        if self.primitives is None:
            return np.full(self.n_edges, np.nan)
        return self.primitives.length[self.edge_primitive]

    def nearest_position(self, x: float, y: float) -> int:
        """Index of the lattice position whose node is nearest (x, y), or -1 if that node is blocked."""
        i = round((x - self.node_origin[0]) / self.step_m)
        j = round((y - self.node_origin[1]) / self.step_m)
        ni, nj = self.position_lookup.shape
        if not (0 <= i < ni and 0 <= j < nj):
            return -1
        return int(self.position_lookup[i, j])

    def states_at_position(self, position: int, heading: int | None = None, speed: int | None = None) -> IntArray:
        """All states at a position, optionally fixing heading index and speed level."""
        hs = np.arange(self.n_headings) if heading is None else np.array([heading])
        ss = np.arange(self.n_speeds) if speed is None else np.array([speed])
        if heading is not None and not 0 <= heading < self.n_headings:
            raise InvalidInput("heading", f"a heading index in 0..{self.n_headings - 1}", heading)
        if speed is not None and not 0 <= speed < self.n_speeds:
            raise InvalidInput("speed", f"a speed level in 0..{self.n_speeds - 1}", speed)
        grid = position * self.states_per_position + hs[:, None] * self.n_speeds + ss[None, :]
        return np.asarray(grid.ravel(), dtype=np.int64)

    @classmethod
    def from_edges(
        cls, n_states: int, src: npt.ArrayLike, dst: npt.ArrayLike, duration: npt.ArrayLike
    ) -> tuple[MotionGraph, IntArray]:
        """An abstract graph (no geometry) from an edge list; parallel edges are allowed.

        Returns the graph and ``order``: graph edge ``k`` is input edge ``order[k]`` (edges are
        stored sorted by source), so per-edge inputs such as ``Phi`` rows are ``phi[order]``.
        Used for the thesis' small examples and for property tests against networkx.
        """
        s = np.asarray(src, dtype=np.int64)
        d = np.asarray(dst, dtype=np.int64)
        t = np.asarray(duration, dtype=np.float64)
        if not (s.shape == d.shape == t.shape) or s.ndim != 1:
            raise InvalidInput("edges", "src, dst and duration arrays of one equal length")
        if s.size and (min(s.min(), d.min()) < 0 or max(s.max(), d.max()) >= n_states):
            raise InvalidInput("edges", f"state ids in 0..{n_states - 1}")
        if bool((t <= 0).any()) or not bool(np.isfinite(t).all()):
            raise InvalidInput("duration", "positive finite traversal times")
        order = np.argsort(s, kind="stable")
        indptr = np.concatenate([[0], np.cumsum(np.bincount(s, minlength=n_states))]).astype(np.int64)
        graph = cls(
            kind="abstract",
            n_headings=1,
            n_speeds=1,
            speeds_mps=(),
            step_m=1.0,
            node_origin=(0.0, 0.0),
            position_xy=np.zeros((n_states, 2)),
            position_lookup=np.zeros((0, 0), dtype=np.int32),
            indptr=indptr,
            edge_src=s[order].astype(np.int32),
            edge_dst=d[order].astype(np.int32),
            edge_duration=t[order],
            edge_primitive=np.zeros(s.size, dtype=np.int16),
            primitives=None,
        )
        return graph, order.astype(np.int64)
