import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.lattice import LatticeConfig, RoadmapConfig, build_lattice, build_roadmap
from shared.lattice.primitives import ROTATE
from shared.maps.grid import OCCUPIED, OccupancyGrid


def open_grid(width_cells: int, height_cells: int, resolution: float = 0.1) -> OccupancyGrid:
    return OccupancyGrid(np.zeros((height_cells, width_cells), dtype=np.int8), resolution)


def test_open_floor_has_every_state_and_consistent_edges() -> None:
    g = build_lattice(open_grid(40, 30), LatticeConfig(step_m=0.5, footprint_radius_m=0.0))
    assert g.n_states == 8 * 6 * 8 * 4  # 8 x 6 nodes, 8 headings, 4 speed levels
    prims = g.primitives
    assert prims is not None
    src_pos, dst_pos = g.state_position(g.edge_src), g.state_position(g.edge_dst)
    moved = g.position_xy[dst_pos] - g.position_xy[src_pos]
    assert np.allclose(moved / 0.5, prims.steps[g.edge_primitive])
    assert (g.state_heading(g.edge_dst) == prims.end_heading[g.edge_primitive]).all()
    assert (g.state_speed_level(g.edge_src) == prims.start_speed[g.edge_primitive]).all()
    assert (np.diff(g.edge_src) >= 0).all() and g.indptr[-1] == g.n_edges
    assert (g.edge_duration > 0).all()


def test_no_edge_crosses_a_one_cell_wall() -> None:
    """
    A 4 m x 2 m floor with a wall one cell (0.1 m) thick at x = 2.0 .. 2.1, full height.
    """
    cells = np.zeros((20, 40), dtype=np.int8)
    cells[:, 20] = OCCUPIED
    g = build_lattice(OccupancyGrid(cells, 0.1), LatticeConfig(step_m=0.25, footprint_radius_m=0.0))
    x0 = g.state_xy(g.edge_src)[:, 0]
    x1 = g.state_xy(g.edge_dst)[:, 0]
    assert g.n_edges > 0
    assert not ((x0 < 2.0) & (x1 > 2.1)).any() and not ((x0 > 2.1) & (x1 < 2.0)).any()


def test_footprint_keeps_the_robot_centre_away_from_obstacles() -> None:
    cells = np.zeros((40, 40), dtype=np.int8)
    cells[18:22, 18:22] = OCCUPIED  # a 0.4 m box in the middle of a 4 m square
    g = build_lattice(OccupancyGrid(cells, 0.1), LatticeConfig(step_m=0.25, footprint_radius_m=0.35))
    xy = g.position_xy
    dx = np.maximum(np.maximum(1.8 - xy[:, 0], xy[:, 0] - 2.2), 0)
    dy = np.maximum(np.maximum(1.8 - xy[:, 1], xy[:, 1] - 2.2), 0)
    assert (np.hypot(dx, dy) > 0.35 - 0.05).all()  # within half a cell of the exact clearance
    assert g.nearest_position(2.0, 2.0) == -1
    assert g.nearest_position(0.625, 0.625) >= 0


def test_rotation_in_place_connects_headings_at_standstill() -> None:
    g = build_lattice(open_grid(20, 20), LatticeConfig(step_m=0.5, footprint_radius_m=0.0))
    prims = g.primitives
    assert prims is not None
    rot = prims.kind[g.edge_primitive] == ROTATE
    assert (g.state_position(g.edge_src[rot]) == g.state_position(g.edge_dst[rot])).all()
    assert (g.state_speed_level(g.edge_src[rot]) == 0).all()


def test_roadmap_is_an_8_connected_multigraph() -> None:
    g = build_roadmap(open_grid(30, 30, 0.1), RoadmapConfig(step_m=1.0, speeds_mps=(0.5, 1.0), footprint_radius_m=0.0))
    assert g.n_states == 9 and g.kind == "roadmap"
    centre = g.nearest_position(1.5, 1.5)
    out = slice(g.indptr[centre], g.indptr[centre + 1])
    assert g.edge_dst[out].size == 16  # 8 neighbours x 2 speeds: parallel edges
    assert len(set(g.edge_dst[out].tolist())) == 8


def test_a_step_larger_than_the_map_is_refused() -> None:
    with pytest.raises(InvalidInput) as err:
        build_lattice(open_grid(3, 3), LatticeConfig(step_m=1.0))
    assert err.value.field == "step_m"


def test_the_bundled_warehouse_reaches_the_benchmark_size(warehouse_lattice) -> None:  # type: ignore[no-untyped-def]
    assert warehouse_lattice.n_states >= 100_000
    assert warehouse_lattice.nbytes < 1.5 * 2**30
