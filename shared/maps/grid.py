"""The occupancy-grid map model.

Cells follow the ROS ``nav_msgs/OccupancyGrid`` convention: ``-1`` unknown, ``0`` free,
``100`` occupied, values in between an occupancy probability in percent. Row 0 is the
*bottom* row (smallest y), so cell ``(row, col)`` covers the square
``[ox + col*r, ox + (col+1)*r) x [oy + row*r, oy + (row+1)*r)`` in map-frame metres.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from shared.errors import InvalidInput, NotFound

FREE = 0
OCCUPIED = 100
UNKNOWN = -1


@dataclass(frozen=True)
class PointOfInterest:
    """A named place on the map (dock, charger, rack face) in map-frame metres."""

    name: str
    x: float
    y: float
    kind: str = "poi"


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2-D occupancy grid.

    Attributes
    ----------
    cells:
        ``int8`` array of shape (rows, cols): -1 unknown, 0..100 occupancy percent.
    resolution:
        Edge length of one cell in metres.
    origin:
        Map-frame (x, y) in metres of the lower-left corner of cell (0, 0).
    points_of_interest:
        Named places used to define tasks.
    """

    cells: npt.NDArray[np.int8]
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    points_of_interest: tuple[PointOfInterest, ...] = field(default=())
    name: str = "map"

    def __post_init__(self) -> None:
        if self.cells.ndim != 2 or self.cells.size == 0:
            raise InvalidInput("cells", "a non-empty 2-D array", self.cells.shape)
        if self.cells.dtype != np.int8:
            raise InvalidInput("cells", "dtype int8", str(self.cells.dtype))
        bad = (self.cells < UNKNOWN) | (self.cells > OCCUPIED)
        if bool(bad.any()):
            raise InvalidInput("cells", "values -1 (unknown) or 0..100 (occupancy percent)")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise InvalidInput("resolution", "a positive number of metres per cell", self.resolution)
        if not all(np.isfinite(v) for v in self.origin):
            raise InvalidInput("origin", "finite (x, y) metres", self.origin)
        self.cells.setflags(write=False)

    @property
    def rows(self) -> int:
        return int(self.cells.shape[0])

    @property
    def cols(self) -> int:
        return int(self.cells.shape[1])

    @property
    def width_m(self) -> float:
        """Width of the mapped area in metres: ``cols * resolution``."""
        return self.cols * self.resolution

    @property
    def height_m(self) -> float:
        """Height of the mapped area in metres: ``rows * resolution``."""
        return self.rows * self.resolution

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the mapped area in metres."""
        ox, oy = self.origin
        return (ox, oy, ox + self.width_m, oy + self.height_m)

    def content_hash(self) -> str:
        """SHA-256 over cells, resolution and origin: the map's identity for caches and storage."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.cells).tobytes())
        h.update(np.array([self.rows, self.cols], dtype=np.int64).tobytes())
        h.update(np.array([self.resolution, *self.origin], dtype=np.float64).tobytes())
        return h.hexdigest()

    def blocked_mask(self, *, occupied_from: int = 50, unknown_is_blocked: bool = True) -> npt.NDArray[np.bool_]:
        """Cells a robot may not enter: occupancy >= ``occupied_from`` percent (and unknown cells)."""
        mask = self.cells >= occupied_from
        if unknown_is_blocked:
            mask |= self.cells == UNKNOWN
        return mask

    def inflated_blocked_mask(self, radius_m: float, **kwargs: int | bool) -> npt.NDArray[np.bool_]:
        """Blocked cells grown by a disc of ``radius_m`` metres: a robot *centre* may not enter them.

        A free cell is blocked when the Euclidean distance between its centre and the centre of a
        blocked cell is at most ``radius_m``. Cells outside the map count as blocked.
        """
        if radius_m < 0:
            raise InvalidInput("footprint_radius", "a radius >= 0 metres", radius_m)
        blocked = self.blocked_mask(**kwargs)  # type: ignore[arg-type]
        padded = np.pad(blocked, 1, constant_values=True)
        if radius_m == 0:
            return blocked
        dist_cells = ndimage.distance_transform_edt(~padded)
        inflated = np.asarray(dist_cells, dtype=np.float64) * self.resolution <= radius_m + 1e-9
        return np.asarray(inflated[1:-1, 1:-1], dtype=np.bool_)

    def world_to_cell(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """(row, col) indices of the cells containing map-frame points; may fall outside the grid.

        ``col = floor((x - origin_x) / resolution)``, ``row = floor((y - origin_y) / resolution)``
        (row 0 is the bottom row, at ``origin_y``).

        Parameters
        ----------
        x, y : array_like
            Map-frame coordinates in metres (broadcast together).

        Returns
        -------
        tuple of int64 arrays
            ``(row, col)``; an index outside ``[0, rows)`` or ``[0, cols)`` lies off the map.
        """
        ox, oy = self.origin
        col = np.floor((np.asarray(x, dtype=np.float64) - ox) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y, dtype=np.float64) - oy) / self.resolution).astype(np.int64)
        return row, col

    def cell_center(
        self, row: npt.ArrayLike, col: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Map-frame (x, y) centres of cells, metres: the inverse of :meth:`world_to_cell`.

        ``x = origin_x + (col + 0.5) resolution``, ``y = origin_y + (row + 0.5) resolution``.

        Parameters
        ----------
        row, col : array_like
            Cell indices (broadcast together; row 0 the bottom row).

        Returns
        -------
        tuple of float64 arrays
            ``(x, y)`` in metres.
        """
        ox, oy = self.origin
        x = ox + (np.asarray(col, dtype=np.float64) + 0.5) * self.resolution
        y = oy + (np.asarray(row, dtype=np.float64) + 0.5) * self.resolution
        return x, y

    def sampled_on(self, grid: OccupancyGrid) -> npt.NDArray[np.int8]:
        """This grid's cells at the centres of ``grid``'s cells, ``-1`` where they fall off it.

        How a Nav2 costmap filter reads its mask: by map-frame position, so a mask may have its
        own size, resolution and origin. On a grid of the same size, resolution and origin the
        result is this grid's cells.

        Parameters
        ----------
        grid
            The grid whose cells are sampled (its shape is the result's).

        Returns
        -------
        numpy.ndarray
            int8 cells of ``grid``'s shape.
        """
        xs, _ = grid.cell_center(0, np.arange(grid.cols))
        _, ys = grid.cell_center(np.arange(grid.rows), 0)
        row, _ = self.world_to_cell(0.0 * ys + self.origin[0], ys)
        _, col = self.world_to_cell(xs, 0.0 * xs + self.origin[1])
        on_rows, on_cols = (row >= 0) & (row < self.rows), (col >= 0) & (col < self.cols)
        out = self.cells[np.ix_(np.clip(row, 0, self.rows - 1), np.clip(col, 0, self.cols - 1))]
        return np.where(on_rows[:, None] & on_cols[None, :], out, np.int8(UNKNOWN)).astype(np.int8)

    def poi(self, name: str) -> PointOfInterest:
        for p in self.points_of_interest:
            if p.name == name:
                return p
        raise NotFound("point of interest", name)

    def with_points_of_interest(self, pois: tuple[PointOfInterest, ...]) -> OccupancyGrid:
        return OccupancyGrid(self.cells, self.resolution, self.origin, pois, self.name)
