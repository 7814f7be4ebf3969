"""A small neighbourhood (x 1..3, y -2..2, speeds 0.5 and 1 m/s: 960 connections) and an open map, built once."""

from __future__ import annotations

import numpy as np
import pytest

from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.trajectories import Family, TrajectoryLibrary, build_library
from shared.maps.grid import OccupancyGrid
from tests.shared.control_sets.tiny import tiny_library

SMALL = Neighbourhood(step_m=1.0, speeds_mps=(0.5, 1.0), x_cells=(1, 3), y_cells=(-2, 2))
FAMILY = Family(tangents=(0.4, 0.75), durations=(0.9, 1.0, 1.3))


@pytest.fixture(scope="session")
def small_library() -> TrajectoryLibrary:
    return build_library(SMALL, FAMILY)


@pytest.fixture(scope="session")
def open_grid() -> OccupancyGrid:
    """12 m x 12 m without obstacles, 0.5 m cells."""
    return OccupancyGrid(np.zeros((24, 24), dtype=np.int8), 0.5, name="open")


@pytest.fixture(scope="session")
def open_builder(open_grid: OccupancyGrid, small_library: TrajectoryLibrary) -> LatticeBuilder:
    return LatticeBuilder(open_grid, small_library)


@pytest.fixture(scope="session")
def tiny() -> TrajectoryLibrary:
    """The enumerable neighbourhood of ``tests/shared/control_sets/tiny.py``."""
    return tiny_library()
