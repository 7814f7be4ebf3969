"""In-memory ports around the 8 m x 4 m floor lattice (tests/shared/learning/floor.py) with real spec versions.

Versions hold GeoJSON; the planner port builds each version's feature matrix on the one floor
graph (and the corrections features for ``cells_m``), as planner workers would. A version may
claim another lattice (``lattice=``) to test what is refused; its graph stays the floor's.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shared.contracts.common import LatticeSettings, TaskMsg
from shared.contracts.learner import SessionCreate, SessionView
from shared.contracts.planner import StyleRef
from shared.contracts.store import AssignmentMsg, SpecVersionMsg
from shared.errors import Conflict, NotFound
from shared.lattice.config import LatticeConfig
from shared.learning.corrections.features import correction_features
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.rules.features import feature_matrix
from shared.rules.geojson import spec_from_geojson, spec_to_geojson
from shared.rules.model import Rule, Spec
from shared.sessions.local import LocalPlanner
from shared.sessions.memory import MemoryLog, Recorder, linear_version
from shared.sessions.service import SessionService
from tests.shared.learning.floor import floor

LATTICE = LatticeSettings.of(LatticeConfig(step_m=0.5, speeds_mps=(0.0, 0.5, 1.0), footprint_radius_m=0.0))
MAP = "f" * 64


@dataclass
class Specs:
    """Linear spec versions with real rules (the spec-source port)."""

    versions: dict[str, list[SpecVersionMsg]] = field(default_factory=dict)
    fleet: list[AssignmentMsg] = field(default_factory=list)

    def assignments(self) -> list[AssignmentMsg]:
        return list(self.fleet)

    def add(self, spec_id: str, rules: Sequence[Rule], lattice: LatticeSettings = LATTICE) -> SpecVersionMsg:
        vs = self.versions.setdefault(spec_id, [])
        base = vs[-1].version if vs else 0
        geo = spec_to_geojson(Spec(tuple(rules), spec_id))
        return self._append(spec_id, base, geo, weights=None, lattice=lattice, author="t", message="m")

    def _append(
        self,
        spec_id: str,
        base: int,
        geojson: dict[str, Any],
        *,
        weights: Sequence[float] | None,
        lattice: LatticeSettings,
        author: str,
        message: str,
    ) -> SpecVersionMsg:
        vs = self.versions.setdefault(spec_id, [])
        if base != len(vs):
            raise Conflict(f"spec {spec_id}: base_version {base} is not the latest version {len(vs)}")
        v = SpecVersionMsg(
            spec_id=spec_id,
            version=len(vs) + 1,
            parent=base or None,
            map_hash=MAP,
            author=author,
            message=message,
            created_at="t",
            geojson=geojson,
            weights=None if weights is None else list(weights),
            lattice=lattice,
        )
        vs.append(v)
        return v

    def version(self, spec_id: str, version: int | None = None) -> SpecVersionMsg:
        return linear_version(self.versions, spec_id, version)

    def revise(
        self, spec_id: str, base_version: int, weights: Sequence[float], *, author: str, message: str
    ) -> SpecVersionMsg:
        base = self.version(spec_id, base_version)
        return self._append(
            spec_id, base_version, base.geojson, weights=weights, lattice=base.lattice, author=author, message=message
        )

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
        base = self.version(spec_id, base_version)
        return self._append(
            spec_id,
            base_version,
            geojson,
            weights=weights,
            lattice=lattice or base.lattice,
            author=author,
            message=message,
        )


@dataclass
class FloorPlanners:
    """Each version's planner on the floor graph, built once (the planner port)."""

    specs: Specs
    built: dict[tuple[str, int, float | None], LocalPlanner] = field(default_factory=dict)

    def planner(
        self, spec_id: str, spec_version: int, style: StyleRef | None = None, *, cells_m: float | None = None
    ) -> LocalPlanner:
        if style is not None:
            raise NotFound("robot type style", f"{style.robot_type}@{style.version}")
        key = (spec_id, spec_version, cells_m)
        if key not in self.built:
            v = self.specs.version(spec_id, spec_version)
            spec = spec_from_geojson(v.geojson)
            graph = floor()
            if cells_m is None:
                local = LocalPlanner(
                    InProcessPlanner(graph, feature_matrix(graph, spec, mode=v.lattice.features)),
                    spec,
                    map_hash=MAP,
                    lattice=v.lattice,
                )
            else:
                cf = correction_features(graph, cells_m)
                local = LocalPlanner(
                    InProcessPlanner(graph, cf.matrix()), spec, map_hash=MAP, lattice=v.lattice, cells=cf
                )
            self.built[key] = local
        return self.built[key]


@dataclass
class FloorWorld:
    log: MemoryLog = field(default_factory=MemoryLog)
    specs: Specs = field(default_factory=Specs)
    out: Recorder = field(default_factory=Recorder)
    ids: itertools.count[int] = field(default_factory=itertools.count)

    def __post_init__(self) -> None:
        self.planners = FloorPlanners(self.specs)

    def service(self) -> SessionService:
        return SessionService(
            events=self.log,
            specs=self.specs,
            planners=self.planners,
            robots=self.out,
            notify=self.out,
            new_id=lambda: f"s{next(self.ids)}",
        )


def create(svc: SessionService, spec_id: str, tasks: Sequence[Task], strategy: str, **params: Any) -> SessionView:
    req = SessionCreate(
        spec_id=spec_id,
        tasks=[TaskMsg.of(t) for t in tasks],
        strategy=strategy,
        robots={tasks[0].task_id: ["r1"]},
        **params,
    )
    return svc.create(req)


def cost(r: Any, w: np.ndarray[Any, Any]) -> float:
    """``t(P) + phi(P) . w`` of a path view or a plan result (seconds)."""
    return float(r.travel_time + np.dot(np.asarray(r.phi), w))
