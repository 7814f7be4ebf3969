"""What a learning session changed: time and entropy ratios and each task's path, before and after.

"Before" is the specification as written (every rule obeyed, the initial weights ``w0``),
"after" the session's estimate. Ratios follow thesis 5.2.4: the task time ratio is the mean
duration of the tasks' optimal paths over that of their fastest paths (rules ignored), the
entropy ratio ``eta = H_G / H_G'`` (eqs. 5.4-5.6) compares the specification's graph with the
rule-free one. A task counts as converged when the path the estimate picks for it is the
best path approved so far (equivalent paths, Definition 3, count as the same).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from shared.learning.session import SessionState
from shared.planning.dijkstra import InProcessPlanner
from shared.planning.metrics import entropy_ratio
from shared.planning.task import PlanResult

FloatArray = npt.NDArray[np.float64]


def _path(r: PlanResult, labels: list[str], signs: npt.NDArray[Any]) -> dict[str, Any]:
    return {
        "travel_time": r.travel_time,
        "violations": [labels[i] for i in np.nonzero((r.phi > 0) & (signs > 0))[0]],
        "poses": np.round(r.poses[:, :2], 3).tolist(),
    }


def session_report(state: SessionState, planner: InProcessPlanner, estimate: FloatArray) -> dict[str, Any]:
    """Before/after figures of one session, planned in-process on the session's graph.

    Parameters
    ----------
    state
        The session (its tasks and best approved paths).
    planner
        The in-process planner of the session's (map, spec, version).
    estimate
        The learned weights (one per constraint, seconds per unit of violation).

    Returns
    -------
    dict
        ``time_ratio`` and ``entropy_ratio`` each as ``{"before", "after"}`` (dimensionless,
        thesis 5.2.4), ``tasks``: per task the path before and after (duration in s, violated
        rules, x/y in m) and ``changed``, and ``tasks_converged``.
    """
    features = planner.features
    labels = [c.label for c in features.constraints]
    tasks = list(state.config.tasks)
    w0 = features.initial_weights()
    before, after, fastest = planner.plan_batch(tasks, np.vstack([w0, estimate, np.zeros(planner.dim)]))
    fast = float(np.mean([r.travel_time for r in fastest]))
    rows = []
    converged = 0
    for t, b, a, best in zip(tasks, before, after, state.best, strict=True):
        converged += a.equivalent_to(best.result, tol=1e-6)
        rows.append(
            {
                "task_id": t.task_id,
                "before": _path(b, labels, features.signs),
                "after": _path(a, labels, features.signs),
                "changed": not a.equivalent_to(b, tol=1e-6),
            }
        )
    return {
        "time_ratio": {
            "before": float(np.mean([r.travel_time for r in before])) / fast,
            "after": float(np.mean([r.travel_time for r in after])) / fast,
        },
        "entropy_ratio": {"before": entropy_ratio(planner, w0), "after": entropy_ratio(planner, estimate)},
        "tasks": rows,
        "tasks_converged": converged,
    }
