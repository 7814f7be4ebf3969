import numpy as np
import pytest

from shared.errors import InvalidInput, NotFound
from shared.maps.grid import OCCUPIED, UNKNOWN, OccupancyGrid, PointOfInterest


def grid_from(rows: list[str], resolution: float = 1.0) -> OccupancyGrid:
    """Rows drawn top (largest y) first: '.' free, '#' occupied, '?' unknown."""
    table = {".": 0, "#": OCCUPIED, "?": UNKNOWN}
    cells = np.array([[table[c] for c in r] for r in rows[::-1]], dtype=np.int8)
    return OccupancyGrid(cells, resolution)


def test_rows_are_bottom_first_and_cells_map_to_metres() -> None:
    g = grid_from(["#..", "..."], resolution=0.5)  # the '#' is the top-left cell
    assert g.cells[1, 0] == OCCUPIED and g.cells[0, 0] == 0
    row, col = g.world_to_cell([0.1, 1.4], [0.9, 0.2])
    assert row.tolist() == [1, 0] and col.tolist() == [0, 2]
    x, y = g.cell_center(1, 0)
    assert (float(x), float(y)) == (0.25, 0.75)
    assert g.bounds == (0.0, 0.0, 1.5, 1.0)


def test_inflation_grows_obstacles_by_the_radius() -> None:
    """
    .......
    .......
    ...#...     one occupied cell; radius 1 cell blocks its 4-neighbours, 1.5 also the diagonals
    .......
    .......
    """
    g = grid_from([".......", ".......", "...#...", ".......", "......."])
    inflated = g.inflated_blocked_mask(1.0)
    assert inflated[2, 1:6].tolist() == [False, True, True, True, False]
    assert inflated[1, 1:6].tolist() == [False, False, True, False, False]
    wider = g.inflated_blocked_mask(1.5)
    assert wider[1, 1:6].tolist() == [False, True, True, True, False]


def test_map_border_counts_as_blocked_when_inflating() -> None:
    g = grid_from(["......"] * 5)
    assert g.inflated_blocked_mask(1.0)[2].tolist() == [True, False, False, False, False, True]
    assert g.inflated_blocked_mask(1.0)[0].tolist() == [True] * 6
    assert not g.inflated_blocked_mask(0.0).any()


def test_unknown_cells_block_unless_told_otherwise() -> None:
    g = grid_from([".?."])
    assert g.blocked_mask().tolist() == [[False, True, False]]
    assert g.blocked_mask(unknown_is_blocked=False).tolist() == [[False, False, False]]


def test_content_hash_tracks_cells_resolution_and_origin() -> None:
    a = grid_from(["..", ".#"])
    assert a.content_hash() == grid_from(["..", ".#"]).content_hash()
    assert a.content_hash() != grid_from(["..", "#."]).content_hash()
    assert a.content_hash() != grid_from(["..", ".#"], resolution=0.5).content_hash()
    assert a.content_hash() != OccupancyGrid(a.cells.copy(), 1.0, (1.0, 0.0)).content_hash()


@pytest.mark.parametrize(
    ("cells", "resolution", "field"),
    [
        (np.zeros((0, 3), dtype=np.int8), 1.0, "cells"),
        (np.zeros((2, 2), dtype=np.int16), 1.0, "cells"),
        (np.full((2, 2), 101, dtype=np.int8), 1.0, "cells"),
        (np.zeros((2, 2), dtype=np.int8), 0.0, "resolution"),
        (np.zeros((2, 2), dtype=np.int8), float("nan"), "resolution"),
    ],
)
def test_invalid_grids_are_refused_naming_the_field(cells: np.ndarray, resolution: float, field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        OccupancyGrid(cells, resolution)
    assert err.value.field == field


def test_cells_are_read_only_and_pois_found_by_name() -> None:
    g = grid_from(["..."]).with_points_of_interest((PointOfInterest("dock", 0.5, 0.5),))
    with pytest.raises(ValueError, match="read-only"):
        g.cells[0, 0] = 1
    assert g.poi("dock").x == 0.5
    with pytest.raises(NotFound):
        g.poi("nowhere")
