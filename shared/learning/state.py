"""The state of a learning session, as the fold of its events builds it (:mod:`shared.learning.session`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.contracts.learner import Acceptance, Closure, Lifecycle
from shared.contracts.planner import StyleRef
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
    edge_violation: FloatArray | None = None  # per constraint, the median violation of one edge (s, m or 1)
    publish: str = defaults.PUBLISH  # when approved paths reach robots (defaults.PUBLISH_POLICIES)
    cells_m: float | None = None  # the corrections strategy: it plans on cost-map cells of this side (m)
    lam: float = defaults.LAMBDA  # the corrections strategy: lambda of eq. 9.12
    cost_map: CostMapSpace | None = None  # the corrections strategy: its cells and primitives
    style: StyleRef | None = None  # plan on a robot type's control-set lattice (thesis ch. 8), else the spec's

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
    confirms: int | None = None  # the query whose answer this one asks again

    @property
    def paths(self) -> tuple[Candidate, ...]:
        """The paths shown: ``(a,)`` or ``(a, b)``."""
        return (self.a,) if self.single else (self.a, self.b)


@dataclass(frozen=True, eq=False)
class Doubt:
    """An answer waiting for its confirmation: its half-spaces are held back and its path not yet approved.

    The same pair is asked again until two answers agree; the outvoted answers are dropped.
    """

    original: int
    task_index: int
    a: Candidate
    b: Candidate
    reason: str
    votes: tuple[tuple[int, str], ...]  # (iteration, choice), the original first

    def winner(self) -> str | None:
        """The choice two answers agree on, if any."""
        choices = [c for _, c in self.votes]
        return next((c for c in choices if choices.count(c) >= 2), None)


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
    ended_because: str | None = None  # why the session ended: its queries over, accepted or closed
    last_task: int | None = None
    initial: tuple[Candidate, ...] = ()  # each task's P0 (every rule obeyed)
    shown: tuple[tuple[int, Candidate], ...] = ()  # (task index, candidate) of every query posed
    row_answer: tuple[int, ...] = ()  # the iteration whose answer added each row of ``feasible``
    answered: tuple[tuple[int, Candidate, Candidate, str], ...] = ()  # (task, a, b, choice) per answer
    corrections: tuple[Corrected, ...] = ()  # answers that were corrections (choice "correct" in answered)
    history: tuple[int, ...] = ()  # earlier spec versions of the session, oldest first
    proposals: tuple[Proposed, ...] = ()
    doubt: Doubt | None = None
    overruled: tuple[int, ...] = ()  # answers outvoted by the answers confirming them
    accepted: Acceptance | None = None  # its revision was written as a spec version
    closure: Closure | None = None  # a user closed it without accepting it
    released: bool = False  # the release of its robots was sent after it was accepted or closed

    @property
    def done(self) -> bool:
        return self.ended_because is not None or (self.answers >= self.config.budget and self.doubt is None)

    @property
    def lifecycle(self) -> Lifecycle:
        """``open``, ``done``, ``accepted`` or ``closed`` (:data:`~shared.contracts.learner.Lifecycle`)."""
        if self.accepted is not None:
            return "accepted"
        if self.closure is not None:
            return "closed"
        return "done" if self.done else "open"

    @property
    def holds_robots(self) -> bool:
        """Whether the session's robots are its own: until it is accepted or closed."""
        return self.accepted is None and self.closure is None

    @property
    def releasing(self) -> bool:
        """Whether the session ended (accepted or closed) and the release of the robots it names
        is not known to have been sent (a learner stopped in between sends it on start)."""
        return not self.holds_robots and not self.released and any(self.config.robots.values())

    def set_aside(self) -> set[int]:
        """Iterations whose answers do not count (yet): outvoted, or waiting for a confirmation."""
        held = {it for it, _ in self.doubt.votes} if self.doubt is not None else set()
        return held | set(self.overruled)

    def active(self) -> tuple[HalfSpaces, tuple[int, ...]]:
        """The learned half-spaces that count, with the iteration of each row."""
        aside = self.set_aside()
        keep = np.array([it not in aside for it in self.row_answer], dtype=bool)
        rows = tuple(it for it in self.row_answer if it not in aside)
        return HalfSpaces(self.feasible.a[keep], self.feasible.b[keep]), rows

    def evidence(self) -> list[tuple[int, int, Candidate, Candidate, str]]:
        """(iteration, task, a, b, choice) of every answer that counts."""
        aside = self.set_aside()
        return [(it, *x) for it, x in enumerate(self.answered, start=1) if it not in aside]

    def estimate(self) -> FloatArray:
        """Weights of the best path last approved (P0's weights before any answer)."""
        return self.best[self.last_task if self.last_task is not None else 0].weights


def penalty_horizon(state: SessionState) -> float:
    """Twice the longest initial best path plus 1 s: no detour of the session's tasks takes longer (s)."""
    return 2.0 * max(c.result.travel_time for c in state.initial) + 1.0


def prior_upper(state: SessionState) -> FloatArray:
    """The highest weight that still matters for the session's tasks, per constraint.

    A penalty ``w_i`` with ``w_i m_i > H`` (``m_i`` the median violation of one edge, ``H`` the
    :func:`penalty_horizon`) makes violating even one edge's worth costlier than every detour of
    the session's tasks, so the priors and samples of the strategies stop there (penalties in s per
    unit of violation, capped by the bounds of thesis 5.2.2). Rewards keep their upper bound 0.
    """
    cfg = state.config
    m = cfg.edge_violation if cfg.edge_violation is not None else np.ones(cfg.dim)
    return np.minimum(cfg.upper, penalty_horizon(state) / np.maximum(m, 1e-9))
