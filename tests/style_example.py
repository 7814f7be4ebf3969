"""A small driving style learned end to end (3 s): two simulated demonstrations on an open floor.

The neighbourhood and family are those of ``tests/shared/control_sets/conftest.py``; ``k = 8``
connections per start, so the learned set is much smaller than the full one.
"""

from __future__ import annotations

import numpy as np

from shared.control_sets.demonstrations import POSE_COLUMNS, Estimate, SimulatedDriver, path_poses
from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.learning import full_lattice, learn_style, plan_style, style_planner
from shared.control_sets.mkscs import ControlSetSolution
from shared.control_sets.style import DrivingStyle
from shared.control_sets.trajectories import TrajectoryLibrary, build_library
from shared.maps.grid import OccupancyGrid
from shared.planning import Pose, Task
from tests.shared.control_sets.conftest import FAMILY, SMALL

FLOOR = OccupancyGrid(np.zeros((16, 16), dtype=np.int8), 0.5, name="floor")  # 8 m x 8 m
DRIVES = (Task("a", Pose(0.5, 0.5, 0, 1), Pose(6.5, 7.5)), Task("b", Pose(7.5, 1.5, 3, 0), Pose(1.5, 6.5)))


def learn_small(
    library: TrajectoryLibrary | None = None,
    name: str = "careful",
    weights: tuple[float, float, float] = (0.2, 0.9, 0.6),
) -> tuple[DrivingStyle, Estimate, ControlSetSolution]:
    """The style, estimate and control-set solution of a driver of ``weights`` from :data:`DRIVES` on :data:`FLOOR`."""
    library = library or build_library(SMALL, FAMILY)
    user = SimulatedDriver(name, weights)
    builder = LatticeBuilder(FLOOR, library)
    lattice = full_lattice(builder, user.weights)
    planner = style_planner(lattice)
    rng = np.random.default_rng(3)
    demos = []
    for t in DRIVES:
        edges = plan_style(planner, lattice, t, user.weights)
        demos.append(user.demonstrate(lattice.features[edges].sum(axis=0), t.start, t.goal, np.zeros((0, 5)), rng))
    return learn_style(name, FLOOR, demos, library=library, k=8, rng=rng, samples=8, time_limit_s=1.0, builder=builder)


def small_style() -> DrivingStyle:
    return learn_small()[0]


def demonstration_csvs(weights: tuple[float, float, float] = (0.2, 0.9, 0.6)) -> list[str]:
    """The drives of :data:`DRIVES` a driver of ``weights`` would make, as CSV text (16 poses per edge)."""
    lattice = full_lattice(LatticeBuilder(FLOOR, build_library(SMALL, FAMILY)), weights)
    planner = style_planner(lattice)
    out = []
    for t in DRIVES:
        edges = plan_style(planner, lattice, t, weights)
        poses = path_poses(lattice, edges, [t.start.x, t.start.y])
        out.append("\n".join([",".join(POSE_COLUMNS), *(",".join(f"{v:.6g}" for v in row) for row in poses)]))
    return out
