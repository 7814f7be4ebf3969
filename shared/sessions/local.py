"""The session planner port on an in-process planner (planner workers and tests use it)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from shared.contracts.common import ConstraintInfo, LatticeSettings, LatticeStats
from shared.contracts.planner import ConstraintsReply, CostMapMsg, EvaluatedPath
from shared.errors import InvalidInput
from shared.learning.corrections.features import CorrectionFeatures
from shared.planning.dijkstra import InProcessPlanner
from shared.planning.metrics import entropy_ratio
from shared.planning.task import PlanResult, Task
from shared.rules.features import FeatureMatrix
from shared.rules.measure import UNITS
from shared.rules.model import Spec
from shared.sessions.ports import FloatArray
from shared.sessions.snapping import snap_correction

IntArray = npt.NDArray[np.int64]

MAX_ENTROPY_ROWS = 16


def constraint_table(features: FeatureMatrix, spec: Spec) -> list[ConstraintInfo]:
    """What each weight means: its rule, kind, sign, bounds (thesis 5.2.2) and unit."""
    names = {r.rule_id: r.name or r.rule_id for r in spec.rules}
    w0 = features.initial_weights()
    unit = UNITS[features.mode]
    smallest = features.edge_violation()
    return [
        ConstraintInfo(
            index=c.index,
            rule_id=c.rule_id,
            rule_name=names.get(c.rule_id, c.rule_id),
            label=c.label,
            kind=c.kind.value,
            sign=c.sign,  # type: ignore[arg-type]
            lower=float(features.lower[c.index]),
            upper=float(features.upper[c.index]),
            initial=float(w0[c.index]),
            unit=unit,
            edge_violation=float(smallest[c.index]),
        )
        for c in features.constraints
    ]


class LocalPlanner:
    """:class:`~shared.sessions.ports.SessionPlanner` on one in-process planner.

    With ``cells`` the planner plans on the features of learning from corrections (its
    ``features`` are ``cells.matrix()``) and answers :meth:`cost_map`.
    """

    def __init__(
        self,
        planner: InProcessPlanner,
        spec: Spec,
        *,
        map_hash: str,
        lattice: LatticeSettings,
        build_s: float = 0.0,
        cells: CorrectionFeatures | None = None,
    ) -> None:
        self.planner, self.spec, self.cells = planner, spec, cells
        self._reply = ConstraintsReply(
            map_hash=map_hash,
            lattice=lattice,
            constraints=[] if cells is not None else constraint_table(planner.features, spec),
            stats=LatticeStats(
                states=planner.graph.n_states,
                edges=planner.graph.n_edges,
                nbytes=planner.graph.nbytes + phi_bytes(planner.features),
                build_s=round(build_s, 3),
            ),
        )

    @property
    def dim(self) -> int:
        return self.planner.dim

    def plan_batch(self, tasks: Sequence[Task], weights: FloatArray) -> list[list[PlanResult]]:
        return self.planner.plan_batch(tasks, weights)

    def constraints(self) -> ConstraintsReply:
        return self._reply

    def _check(self, weights: FloatArray) -> None:
        if weights.shape[-1] != self.dim or weights.size == 0:
            raise InvalidInput("weights", f"rows of {self.dim} weights (the spec's constraints)", list(weights.shape))

    def entropy_ratios(self, weights: FloatArray) -> list[float]:
        """``eta = H_G / H_G'`` for each weight row (thesis eqs. 5.4-5.6)."""
        wm = np.atleast_2d(weights)
        self._check(wm)
        if wm.shape[0] > MAX_ENTROPY_ROWS:
            raise InvalidInput("weights", f"at most {MAX_ENTROPY_ROWS} weight rows", wm.shape[0])
        return [entropy_ratio(self.planner, w) for w in wm]

    def evaluate(self, paths: Sequence[PlanResult], weights: FloatArray | None = None) -> list[EvaluatedPath]:
        """:meth:`evaluate_edges` of planned paths: ``t(P)``, ``phi(P)`` and ``c(P, w)`` (eq. 4.3) by their edges."""
        return self.evaluate_edges([(p.task_id, p.edges) for p in paths], weights)

    def evaluate_edges(
        self, paths: Sequence[tuple[str, IntArray]], weights: FloatArray | None = None
    ) -> list[EvaluatedPath]:
        """``t(P) = sum t(e)``, ``phi(P) = sum Phi[e]``, ``c(P, w) = t(P) + phi(P) . w`` (eq. 4.3) of
        paths given by their edges on this lattice, under this spec version's features."""
        graph, phi_matrix = self.planner.graph, self.planner.features.phi
        if weights is not None:
            self._check(weights)
        out = []
        for i, (task_id, edges) in enumerate(paths):
            if edges.size and (int(edges.min()) < 0 or int(edges.max()) >= graph.n_edges):
                raise InvalidInput(f"paths[{i}].edges", f"edge ids of this lattice (0..{graph.n_edges - 1})")
            travel = float(graph.edge_duration[edges].sum())
            phi = np.asarray(phi_matrix[edges].sum(axis=0), dtype=np.float64).ravel()
            cost = None if weights is None else travel + float(phi @ np.where(phi > 0, weights, 0.0))
            out.append(EvaluatedPath(task_id=task_id, travel_time=travel, phi=phi, cost=cost))
        return out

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
        """An operator's correction of ``task`` as a lattice path under ``weights`` (see ``snapping``)."""
        return snap_correction(self.planner, task, weights, via=via, drawn=drawn, shown=shown, edges=edges)

    def cost_map(self) -> CostMapMsg:
        """The cost map and motion primitives of a planner on the corrections features."""
        if self.cells is None:
            raise InvalidInput("spec.cells_m", "a cost-map cell side (this planner plans on the rules)")
        cm = self.cells.cost_map
        return CostMapMsg(
            origin=list(cm.origin),
            cell_m=cm.cell_m,
            shape=list(cm.shape),
            rc=cm.rc,
            motions=list(self.cells.motion_names),
        )


def phi_bytes(f: FeatureMatrix) -> int:
    return int(f.phi.data.nbytes + f.phi.indices.nbytes + f.phi.indptr.nbytes)
