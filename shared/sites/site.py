"""A site bundles what a fleet manager starts from: map, traffic rules, tasks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.planning.task import Pose, Task
from shared.rules.model import Spec


@dataclass(frozen=True)
class Site:
    grid: OccupancyGrid
    spec: Spec
    tasks: tuple[Task, ...]


def tasks_between(grid: OccupancyGrid, pairs: list[tuple[str, str]]) -> tuple[Task, ...]:
    """Tasks from (start POI, goal POI) name pairs; the robot starts standing still."""
    out = []
    for a, b in pairs:
        pa, pb = grid.poi(a), grid.poi(b)
        out.append(Task(f"{a}->{b}", Pose(pa.x, pa.y), Pose(pb.x, pb.y)))
    return tuple(out)


def random_task_pairs(grid: OccupancyGrid, n: int, rng: np.random.Generator) -> list[tuple[str, str]]:
    """``n`` distinct ordered POI pairs drawn without replacement."""
    names = [p.name for p in grid.points_of_interest]
    total = len(names) * (len(names) - 1)
    if n > total:
        raise InvalidInput("n", f"at most {total} distinct pairs of {len(names)} points of interest", n)
    picks = rng.choice(total, size=n, replace=False)
    pairs = []
    for k in picks:
        i, j = divmod(int(k), len(names) - 1)
        pairs.append((names[i], names[j if j < i else j + 1]))
    return pairs
