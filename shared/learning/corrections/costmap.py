"""The weight space of learning from corrections without the graph (thesis 9.1).

A cost map ``M`` of square cells and a control set ``B`` of motion primitives make the weights
``[w, u]``: ``w_j >= 0`` per cell (seconds per metre driven in cell ``mu_j``; 1 is the prior, above
1 a penalty, below a reward) and ``u_l >= 1`` per primitive (a factor on its duration). The
learner needs only this space (sizes, neighbours, the cells' geometry); the per-edge features
that map edges into it live with the graph (:mod:`shared.learning.corrections.features`,
planner workers only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class CostMap:
    """The cells of ``M``: square cells of side ``cell_m`` on a ``shape`` grid from ``origin``.

    ``rc[j]`` is (row, col) of cell ``j`` (row 0 at the bottom), ``lookup[row, col]`` its index or -1.
    """

    origin: tuple[float, float]
    cell_m: float
    shape: tuple[int, int]
    rc: IntArray  # (|M|, 2)
    lookup: IntArray  # shape -> cell index or -1

    @property
    def size(self) -> int:
        return int(self.rc.shape[0])

    def centres(self) -> FloatArray:
        """(|M|, 2) map-frame centres of the cells, metres."""
        x = self.origin[0] + (self.rc[:, 1] + 0.5) * self.cell_m
        y = self.origin[1] + (self.rc[:, 0] + 0.5) * self.cell_m
        return np.column_stack([x, y])

    def cell_at(self, x: float, y: float) -> int:
        """Index of the cell of ``M`` containing (x, y), or -1."""
        col, row = int((x - self.origin[0]) // self.cell_m), int((y - self.origin[1]) // self.cell_m)
        if not (0 <= row < self.shape[0] and 0 <= col < self.shape[1]):
            return -1
        return int(self.lookup[row, col])

    def neighbour_pairs(self) -> IntArray:
        """(k, 2) unordered pairs ``(i, j)``, ``i < j``, of 4-adjacent cells of ``M`` (``N(mu)`` of eq. 9.12)."""
        pairs = []
        for dr, dc in ((0, 1), (1, 0)):
            a = self.lookup[: self.shape[0] - dr, : self.shape[1] - dc]
            b = self.lookup[dr:, dc:]
            both = (a >= 0) & (b >= 0)
            pairs.append(np.column_stack([a[both], b[both]]))
        out = np.vstack(pairs).astype(np.int64)
        return np.sort(out, axis=1)

    @classmethod
    def line(cls, n: int, cell_m: float = 1.0) -> CostMap:
        """``n`` cells in one row: the cost map of abstract graphs and of the thesis-sized examples."""
        if n < 1:
            raise InvalidInput("cells", "at least one cell", n)
        rc = np.column_stack([np.zeros(n, dtype=np.int64), np.arange(n, dtype=np.int64)])
        return cls((0.0, 0.0), cell_m, (1, n), rc, np.arange(n, dtype=np.int64)[None, :])


def planner_weights(w: FloatArray, u: FloatArray) -> FloatArray:
    """``v = [w, u - 1]``: the planner weights for which ``t(e) + Phi[e] . v`` is eq. 9.1."""
    return np.concatenate([np.maximum(w, 0.0), np.maximum(u - 1.0, 0.0)])


class CorrectionSpace(Protocol):
    """What Algorithm 7 and the rule proposal need of the features: the cells and the primitives."""

    @property
    def cost_map(self) -> CostMap: ...

    @property
    def motion_names(self) -> tuple[str, ...]: ...

    @property
    def n_cells(self) -> int: ...

    @property
    def n_motions(self) -> int: ...

    @property
    def dim(self) -> int: ...

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray]: ...


class CorrectionSizes:
    """``|M|``, ``|B|`` and the split of ``[w, u]`` of anything with a ``cost_map`` and ``motion_names``."""

    cost_map: CostMap
    motion_names: tuple[str, ...]

    @property
    def n_cells(self) -> int:
        return self.cost_map.size

    @property
    def n_motions(self) -> int:
        return len(self.motion_names)

    @property
    def dim(self) -> int:
        """``|M| + |B|``: the length of ``[w, u]``."""
        return self.n_cells + self.n_motions

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``[phi(P), eta(P)]`` (or ``[w, u]``) -> its environment and motion parts."""
        return x[: self.n_cells], x[self.n_cells :]


@dataclass(frozen=True, eq=False)
class CostMapSpace(CorrectionSizes):
    """A :class:`CorrectionSpace` without edge rows: the cost map and the names of ``B``."""

    cost_map: CostMap
    motion_names: tuple[str, ...]


def cost_map_of(origin: tuple[float, float], cell_m: float, shape: tuple[int, int], rc: IntArray) -> CostMap:
    """A :class:`CostMap` from its cells' (row, col), e.g. as it crossed the bus."""
    rows, cols = shape
    cells = np.asarray(rc, dtype=np.int64).reshape(-1, 2)
    if cells.size and (cells.min() < 0 or cells[:, 0].max() >= rows or cells[:, 1].max() >= cols):
        raise InvalidInput("cost_map.rc", f"cells inside the {rows} x {cols} grid")
    lookup = np.full((rows, cols), -1, dtype=np.int64)
    lookup[cells[:, 0], cells[:, 1]] = np.arange(cells.shape[0])
    if int((lookup >= 0).sum()) != cells.shape[0]:
        raise InvalidInput("cost_map.rc", "distinct cells")
    return CostMap((float(origin[0]), float(origin[1])), float(cell_m), (int(rows), int(cols)), cells, lookup)
