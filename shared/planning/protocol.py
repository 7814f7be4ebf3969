"""The ``Planner`` protocol: what every learning algorithm plans through.

The in-process planner and the bus-backed worker pool both implement it, so a learner runs
unchanged in a test, an experiment, or the fleet.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from shared.planning.task import PlanResult, Task


class Planner(Protocol):
    @property
    def dim(self) -> int:
        """Number of constraints, i.e. the length of a weight vector."""
        ...

    def plan_batch(self, tasks: Sequence[Task], weights: npt.NDArray[np.float64]) -> list[list[PlanResult]]:
        """Optimal paths for every weight row (m x d) and task: ``result[k][j]`` is weight k, task j."""
        ...
