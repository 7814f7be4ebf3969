"""What the session application needs from the world, as protocols."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from shared.contracts.common import LatticeSettings
from shared.contracts.events import SessionNotice
from shared.contracts.planner import ConstraintsReply, CostMapMsg, EvaluatedPath, StyleRef
from shared.contracts.store import AssignmentMsg, SpecVersionMsg
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class EventLog(Protocol):
    """Append-only, per-session logs with idempotency keys (spec_store)."""

    def append(self, session_id: str, idem_key: str, kind: str, body: bytes) -> bool:
        """Store an event; False when the same key and body were stored before (a conflict raises)."""
        ...

    def read(self, session_id: str) -> list[tuple[str, bytes]]:
        """(kind, body) of every event, in order."""
        ...

    def sessions(self) -> list[tuple[str, bytes | None]]:
        """Every logged session: its id, and the body of the ``settled`` event its log ends with
        (None: it ends with another event)."""
        ...


class SpecSource(Protocol):
    """Spec versions (spec_store)."""

    def version(self, spec_id: str, version: int | None = None) -> SpecVersionMsg:
        """A version (the latest when ``version`` is None)."""
        ...

    def revise(
        self, spec_id: str, base_version: int, weights: Sequence[float | None], *, author: str, message: str
    ) -> SpecVersionMsg:
        """A new version with the rules of ``base_version`` and the given weights (None: not learned)."""
        ...

    def write(
        self,
        spec_id: str,
        base_version: int,
        geojson: dict[str, Any],
        *,
        weights: Sequence[float] | None,
        lattice: LatticeSettings | None,
        author: str,
        message: str,
    ) -> SpecVersionMsg:
        """A new version with these rules (and lattice: the base's when None) after ``base_version``."""
        ...

    def assignments(self) -> list[AssignmentMsg]:
        """The fleet document's robot assignments (none when there is no document)."""
        ...


class SessionPlanner(Protocol):
    """Everything a session asks of one spec version's motion graph (planner workers)."""

    @property
    def dim(self) -> int: ...

    def plan_batch(self, tasks: Sequence[Task], weights: FloatArray) -> list[list[PlanResult]]: ...

    def constraints(self) -> ConstraintsReply: ...

    def entropy_ratios(self, weights: FloatArray) -> list[float]: ...

    def evaluate(self, paths: Sequence[PlanResult], weights: FloatArray | None = None) -> list[EvaluatedPath]: ...

    def snap(
        self,
        task: Task,
        weights: FloatArray,
        *,
        via: FloatArray | None = None,
        drawn: FloatArray | None = None,
        shown: IntArray | None = None,
        edges: IntArray | None = None,
    ) -> PlanResult:
        """An operator's correction as a lattice path (thesis 9.1): via-points, a drawn sub-path or edges."""
        ...

    def cost_map(self) -> CostMapMsg:
        """The cells and primitives of a planner on the corrections features (``cells_m``)."""
        ...


class Planners(Protocol):
    def planner(
        self, spec_id: str, spec_version: int, style: StyleRef | None = None, *, cells_m: float | None = None
    ) -> SessionPlanner:
        """The spec version's planner on its rules (on a robot type's learned lattice with ``style``),
        or with ``cells_m`` on the corrections features."""
        ...


class RobotSink(Protocol):
    """Where robots get their paths, and what each robot was sent last."""

    def publish(
        self,
        robot_id: str,
        spec_id: str,
        version: int,
        result: PlanResult,
        reason: str,
        *,
        session: str | None = None,
        style: StyleRef | None = None,
    ) -> bool:
        """Send ``robot_id`` its path (``session``: the learning session sending it, None for the
        fleet's paths; ``style``: the robot type's driving style it was planned on, None for the
        version's own lattice); False when it drives that path already (nothing was sent)."""
        ...

    def withdraw(self, robot_id: str, spec_id: str, version: int, reason: str) -> bool:
        """Tell ``robot_id`` to stop: a path without poses, saying why (not re-sent while the reason
        holds: False when nothing was sent)."""
        ...

    def sent_by(self, robot_id: str) -> str | None:
        """The learning session that sent ``robot_id`` the path it drives now (None: the fleet sent
        its last path or order to stop, or nothing was ever sent)."""
        ...

    def driven(self, robot_id: str) -> tuple[str, int] | None:
        """The spec and version of the last path or order to stop ``robot_id`` was sent (None:
        nothing was ever sent)."""
        ...

    def flush(self) -> bool:
        """Wait until every path sent so far is stored (what robots asking for their path are told
        after a restart); False when the store did not take them in time."""
        ...


class Notifier(Protocol):
    """Who wants to know a session changed (server push)."""

    def session_changed(self, notice: SessionNotice) -> None: ...
