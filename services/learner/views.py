"""What clients see of a session and of a path."""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.learning import session as ls
from shared.planning.task import PlanResult
from shared.rules.features import FeatureMatrix


def path_summary(r: PlanResult, features: FeatureMatrix) -> dict[str, Any]:
    """What the operator sees of a path: duration, rules broken and followed, timed poses."""
    labels = [c.label for c in features.constraints]
    broken = [labels[i] for i in np.nonzero((r.phi > 0) & (features.signs > 0))[0]]
    followed = [labels[i] for i in np.nonzero((r.phi > 0) & (features.signs < 0))[0]]
    return {
        "task_id": r.task_id,
        "travel_time": r.travel_time,
        "violations": broken,
        "follows": followed,
        "phi": r.phi.tolist(),
        "times": r.arrival.tolist(),
        "poses": r.poses.tolist(),
    }


def session_view(state: ls.SessionState, features: FeatureMatrix, learned: dict[str, Any]) -> dict[str, Any]:
    """A session as its status reply: config, pending query, what was learned, each task's best path."""
    cfg = state.config
    q = state.pending
    pending = None
    if q is not None:
        pending = {
            "iteration": q.iteration,
            "task_index": q.task_index,
            "task_id": cfg.tasks[q.task_index].task_id,
            "a": path_summary(q.a.result, features),
            "b": path_summary(q.b.result, features),
        }
    return {
        "session_id": cfg.session_id,
        "spec_id": cfg.spec_id,
        "spec_version": cfg.spec_version,
        "strategy": cfg.strategy,
        "subset": cfg.subset,
        "iteration": state.answers,
        "budget": cfg.budget,
        "done": state.done,
        "closed": state.closed,
        "pending": pending,
        **learned,
        "constraints": [c.label for c in features.constraints],
        "signs": features.signs.tolist(),
        "best": [path_summary(c.result, features) for c in state.best],
    }
