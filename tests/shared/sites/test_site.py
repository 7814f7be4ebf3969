"""Tasks of a site: between named points of interest, and seeded random pairs of them."""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InvalidInput, NotFound
from shared.maps.grid import OccupancyGrid, PointOfInterest
from shared.planning.task import Pose
from shared.sites.site import random_task_pairs, tasks_between

POIS = (PointOfInterest("dock", 1.0, 2.0), PointOfInterest("rack", 3.5, 0.5), PointOfInterest("charger", 0.5, 0.5))
GRID = OccupancyGrid(np.zeros((10, 10), dtype=np.int8), 0.5, (0.0, 0.0), POIS)


def test_tasks_between_named_points_start_standing_still() -> None:
    [task] = tasks_between(GRID, [("dock", "rack")])
    assert task.task_id == "dock->rack"
    assert task.start == Pose(1.0, 2.0) and task.goal == Pose(3.5, 0.5)
    with pytest.raises(NotFound):
        tasks_between(GRID, [("dock", "nowhere")])


def test_random_pairs_are_distinct_ordered_and_never_a_point_to_itself() -> None:
    pairs = random_task_pairs(GRID, 6, np.random.default_rng(4))
    assert len(set(pairs)) == 6 and all(a != b for a, b in pairs)
    assert set(pairs) == {(a.name, b.name) for a in POIS for b in POIS if a != b}  # all 3 * 2 of them
    assert random_task_pairs(GRID, 4, np.random.default_rng(9)) == random_task_pairs(GRID, 4, np.random.default_rng(9))


def test_more_pairs_than_there_are_is_refused() -> None:
    with pytest.raises(InvalidInput) as err:
        random_task_pairs(GRID, 7, np.random.default_rng(0))
    assert err.value.field == "n"
