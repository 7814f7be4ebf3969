"""The session planner port on an in-process planner (planner workers and tests use it)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from shared.contracts.common import ConstraintInfo, LatticeSettings, LatticeStats
from shared.contracts.planner import ConstraintsReply, EvaluatedPath
from shared.errors import InvalidInput
from shared.planning.dijkstra import InProcessPlanner
from shared.planning.metrics import entropy_ratio
from shared.planning.task import PlanResult, Task
from shared.rules.features import FeatureMatrix
from shared.rules.measure import UNITS
from shared.rules.model import Spec
from shared.sessions.ports import FloatArray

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
    """:class:`~shared.sessions.ports.SessionPlanner` on one in-process planner."""

    def __init__(
        self, planner: InProcessPlanner, spec: Spec, *, map_hash: str, lattice: LatticeSettings, build_s: float = 0.0
    ) -> None:
        self.planner, self.spec = planner, spec
        self._reply = ConstraintsReply(
            map_hash=map_hash,
            lattice=lattice,
            constraints=constraint_table(planner.features, spec),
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


def phi_bytes(f: FeatureMatrix) -> int:
    return int(f.phi.data.nbytes + f.phi.indices.nbytes + f.phi.indptr.nbytes)
