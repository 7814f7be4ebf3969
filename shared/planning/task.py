"""Tasks (start pose, goal position) and plan results."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput


@dataclass(frozen=True)
class Pose:
    """A map-frame position with optional heading index (``h * 45`` degrees) and speed level.

    For a start, an unset heading means "any heading" and an unset speed means level 0
    (standing still); for a goal, unset fields mean "any".
    """

    x: float
    y: float
    heading: int | None = None
    speed: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.x) and math.isfinite(self.y)):
            raise InvalidInput("pose", "finite x and y in metres", (self.x, self.y))
        if self.heading is not None and not 0 <= self.heading < 8:
            raise InvalidInput("pose.heading", "a heading index 0..7 (multiples of 45 degrees)", self.heading)
        if self.speed is not None and self.speed < 0:
            raise InvalidInput("pose.speed", "a speed level >= 0", self.speed)


@dataclass(frozen=True)
class Task:
    """Drive from ``start`` to ``goal``."""

    task_id: str
    start: Pose
    goal: Pose


@dataclass(frozen=True, eq=False)
class PlanResult:
    """The optimal path of one task for one weight vector.

    Attributes
    ----------
    states, edges:
        State ids (start first) and the edge ids between them.
    primitives:
        Primitive id of each edge.
    arrival:
        Time in seconds at which each state is reached (``arrival[0] = 0``).
    travel_time:
        ``t(P) = sum_e t(e)`` seconds.
    phi:
        Violation vector ``phi(P) = sum_{e in P} Phi[e]`` (thesis 4.2.1).
    cost:
        ``c(P, w) = t(P) + phi(P) . w`` (thesis eq. 4.3).
    poses:
        (n, 4): x m, y m, heading rad, speed m/s of each state (empty for abstract graphs).
    """

    task_id: str
    states: npt.NDArray[np.int64]
    edges: npt.NDArray[np.int64]
    primitives: npt.NDArray[np.int64]
    arrival: npt.NDArray[np.float64]
    travel_time: float
    phi: npt.NDArray[np.float64]
    cost: float
    poses: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4)))

    def equivalent_to(self, other: PlanResult, tol: float = 1e-9) -> bool:
        """Same time and violation vector (thesis Definition 3)."""
        return abs(self.travel_time - other.travel_time) <= tol * max(1.0, abs(self.travel_time)) and bool(
            np.allclose(self.phi, other.phi, rtol=0.0, atol=tol)
        )
