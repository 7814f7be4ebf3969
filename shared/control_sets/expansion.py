"""Planning on a control set without a precomputed graph: states expanded by their primitives.

A state lattice planner that has not built the whole graph of a map generates the successors of
a state when it expands it: every primitive of the control set that starts with the state's
heading and speed is translated to the state's position, its end position looked up and its
swept path (the 65 points :class:`~shared.control_sets.lattice.LatticeBuilder` checks) tested
against the map inflated by the robot's footprint. Expanding a state thus costs

    t_expand ~ |E_o| * (one end lookup + up to 65 cell lookups),

``|E_o|`` the primitives of the state's start offset ``o`` (4 rotations of the connections of a
start class, thesis 8.3: ``k`` for a control set of ``k`` connections per start), which is why
the thesis (8, introduction) names the branching factor as what limits a lattice planner's
speed. :class:`ExpansionPlanner` is such a planner (forward Dijkstra, compiled: ``lattice_search``
in ``shared/planning/_dijkstra.c``); it finds the same optimal cost ``sum_e phi(T_e) . w`` (eqs.
8.4-8.5) as the precomputed lattice of the same control set, since it checks each primitive exactly
as the builder does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.neighbourhood import N_HEADINGS
from shared.errors import InvalidInput, PlanningError
from shared.planning._dijkstra import lattice_search

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class ExpansionPath:
    """A path found by expansion: its states, the primitive ids between them (the precomputed
    lattice's ``edge_primitive`` of the same control set) and its cost ``sum phi . w``."""

    states: IntArray
    primitives: IntArray
    cost: float


class ExpansionPlanner:
    """Forward Dijkstra over a control set ``(chosen, member)`` on ``builder``'s map for weights ``w``
    (module docstring); states are numbered as in :meth:`LatticeBuilder.build`'s graph."""

    def __init__(self, builder: LatticeBuilder, chosen: npt.ArrayLike, member: npt.ArrayLike, w: npt.ArrayLike) -> None:
        wv = np.asarray(w, dtype=np.float64)
        if wv.shape != (3,) or not bool(np.isfinite(wv).all()) or bool((wv < 0).any()):
            raise InvalidInput("weights", "3 finite, non-negative weights (time, lon, lat)", wv.tolist())
        prims = builder.primitives(chosen, member)
        lib = builder.library
        self.cost = np.ascontiguousarray(lib.features[prims.connection, prims.member] @ wv, dtype=np.float64)
        if not bool((self.cost > 0).all()):
            raise InvalidInput("weights", "weights that give every primitive a positive cost", wv.tolist())
        x, y, dx, dy = builder.swept(prims.key)
        self.n_offsets = N_HEADINGS * lib.neighbourhood.n_speeds
        self.ptr = np.searchsorted(prims.start_offset, np.arange(self.n_offsets + 1)).astype(np.int64)
        self.di, self.dj = np.ascontiguousarray(dx), np.ascontiguousarray(dy)
        self.end = np.ascontiguousarray(prims.end_offset, dtype=np.int64)
        self.xy = np.ascontiguousarray(np.stack([x, y], axis=2), dtype=np.float64)  # (K, points, 2)
        g = builder.grid
        self._blocked = np.ascontiguousarray(builder.blocked, dtype=np.uint8)
        self._lookup = np.ascontiguousarray(builder.lookup, dtype=np.int32)
        self._pos = (
            np.ascontiguousarray(builder.pos_i, dtype=np.int64),
            np.ascontiguousarray(builder.pos_j, dtype=np.int64),
            np.ascontiguousarray(builder.pos_xy[:, 0], dtype=np.float64),
            np.ascontiguousarray(builder.pos_xy[:, 1], dtype=np.float64),
        )
        self._shape = (int(g.rows), int(g.cols), int(builder.lookup.shape[0]), int(builder.lookup.shape[1]))
        self._frame = (float(g.origin[0]), float(g.origin[1]), float(g.resolution))
        self.n_states = builder.n_positions * self.n_offsets
        self._pred_state = np.empty(self.n_states, dtype=np.int64)
        self._pred_prim = np.empty(self.n_states, dtype=np.int64)

    @property
    def n_primitives(self) -> int:
        return int(self.cost.size)

    def search(self, sources: npt.ArrayLike, targets: npt.ArrayLike) -> tuple[int, float]:
        """Run the search alone: the target state settled first (-1 if none is reachable) and its cost."""
        for name, states in (("sources", sources), ("targets", targets)):
            q = np.asarray(states)
            if q.ndim != 1 or q.size == 0 or bool(((q < 0) | (q >= self.n_states)).any()):
                raise InvalidInput(name, f"a non-empty list of states in 0..{self.n_states - 1}", q.tolist())
        rows, cols, n_i, n_j = self._shape
        return lattice_search(
            self._blocked.ravel(),
            self._lookup.ravel(),
            *self._pos,
            self.ptr,
            self.di,
            self.dj,
            self.end,
            self.cost,
            self.xy.ravel(),
            np.ascontiguousarray(sources, dtype=np.int64),
            np.ascontiguousarray(targets, dtype=np.int64),
            self._pred_state,
            self._pred_prim,
            rows,
            cols,
            n_i,
            n_j,
            int(self.xy.shape[1]),
            *self._frame,
        )

    def plan(self, task_id: str, sources: npt.ArrayLike, targets: npt.ArrayLike) -> ExpansionPath:
        """The cheapest path from any source state to any target state (eqs. 8.4-8.5)."""
        reached, cost = self.search(sources, targets)
        if reached < 0:
            raise PlanningError(f"task {task_id}: the goal is unreachable from the start", task_id=task_id, end="goal")
        states, prims = [reached], []
        while self._pred_state[states[-1]] >= 0:
            prims.append(int(self._pred_prim[states[-1]]))
            states.append(int(self._pred_state[states[-1]]))
        return ExpansionPath(np.array(states[::-1], dtype=np.int64), np.array(prims[::-1], dtype=np.int64), cost)
