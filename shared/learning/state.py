"""The state of a learning session, as the fold of its events builds it (:mod:`shared.learning.session`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.learning import defaults
from shared.learning.corrections.costmap import CostMapSpace
from shared.learning.feedback import HalfSpaces
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Candidate:
    """A weight vector and its optimal path for one task."""

    weights: FloatArray
    result: PlanResult


@dataclass(frozen=True, eq=False)
class SessionConfig:
    session_id: str
    spec_id: str
    spec_version: int
    map_hash: str
    tasks: tuple[Task, ...]
    robots: Mapping[str, tuple[str, ...]]  # task id -> robots driving it
    strategy: str
    budget: int
    seed: int
    lower: FloatArray
    upper: FloatArray
    eps: float = defaults.EPS_S  # seconds, thesis eq. 4.5
    subset: int = defaults.SUBSET  # |L'| of thesis Algorithm 4: tasks considered per query
    p_hat: float = defaults.P_HAT  # accuracy the probabilistic strategies assume (thesis eqs. 6.2, 7.6)
    cells_m: float | None = None  # the corrections strategy: it plans on cost-map cells of this side (m)
    lam: float = defaults.LAMBDA  # the corrections strategy: lambda of eq. 9.12
    cost_map: CostMapSpace | None = None  # the corrections strategy: its cells and primitives

    @property
    def dim(self) -> int:
        return int(self.lower.shape[0])


@dataclass(frozen=True, eq=False)
class Query:
    """Query ``iteration`` of task ``task_index``; ``single``: only ``a`` is shown (``b`` is ``a``)."""

    iteration: int
    task_index: int
    a: Candidate
    b: Candidate
    single: bool = False

    @property
    def paths(self) -> tuple[Candidate, ...]:
        """The paths shown: ``(a,)`` or ``(a, b)``."""
        return (self.a,) if self.single else (self.a, self.b)


@dataclass(frozen=True, eq=False)
class Corrected:
    """Query ``iteration`` answered by a correction ``q`` of its paths ``shown`` (10.2)."""

    iteration: int
    task_index: int
    q: Candidate
    shown: tuple[Candidate, ...]
    explained: bool = True


@dataclass(frozen=True, eq=False)
class Proposed:
    """A rule proposed from the correction of ``iteration``; ``status`` open, accepted, edited, rejected."""

    proposal_id: int
    iteration: int
    rule: dict[str, object]
    weight: float
    cells: int
    status: str = "open"
    spec_version: int | None = None


@dataclass(frozen=True, eq=False)
class SessionState:
    config: SessionConfig
    best: tuple[Candidate, ...]
    feasible: HalfSpaces
    answers: int = 0
    pending: Query | None = None
    closed: str | None = None
    last_task: int | None = None
    shown: tuple[tuple[int, Candidate], ...] = ()  # (task index, candidate) of every query posed
    row_answer: tuple[int, ...] = ()  # the iteration whose answer added each row of ``feasible``
    answered: tuple[tuple[int, Candidate, Candidate, str], ...] = ()  # (task, a, b, choice) per answer
    corrections: tuple[Corrected, ...] = ()  # answers that were corrections (choice "correct" in answered)
    history: tuple[int, ...] = ()  # earlier spec versions of the session, oldest first
    proposals: tuple[Proposed, ...] = ()

    @property
    def done(self) -> bool:
        return self.closed is not None or self.answers >= self.config.budget

    def estimate(self) -> FloatArray:
        """Weights of the best path last approved (P0's weights before any answer)."""
        return self.best[self.last_task if self.last_task is not None else 0].weights


def penalty_horizon(state: SessionState) -> float:
    """Twice the longest best path plus 1 s: a penalty beyond it changes no optimal path (seconds)."""
    return 2.0 * max(c.result.travel_time for c in state.best) + 1.0
