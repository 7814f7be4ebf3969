"""What a learning session changed: time and entropy ratios and each task's path, before and after.

"Before" is the weights the session started from (``w0``: the version's learned weights, the
specification as written elsewhere, every rule obeyed), "after" the session's estimate. Ratios
follow thesis 5.2.4: the task time ratio is the mean duration of the tasks' optimal paths over
that of their fastest paths (rules ignored), the entropy ratio ``eta = H_G / H_G'`` (eqs.
5.4-5.6) compares the specification's graph with the rule-free one. A task counts as converged
when the path the estimate picks for it is the best path approved so far (equivalent paths,
Definition 3, count as the same).
"""

from __future__ import annotations

import numpy as np

from shared.contracts.common import ConstraintInfo
from shared.contracts.revision import BeforeAfter, PathBrief, SessionReport, TaskReport
from shared.learning.session import SessionState
from shared.planning.task import PlanResult
from shared.sessions.ports import FloatArray, SessionPlanner


def path_brief(r: PlanResult, constraints: list[ConstraintInfo]) -> PathBrief:
    broken = [constraints[i].label for i in np.nonzero(r.phi > 0)[0] if constraints[i].sign > 0]
    return PathBrief(travel_time=float(r.travel_time), violations=broken, poses=np.round(r.poses[:, :2], 3).tolist())


def _ratio(paths: list[PlanResult], fastest_mean_s: float) -> float:
    """Mean duration over the fastest mean; 1 when every task is already at its goal (0 / 0)."""
    mean = float(np.mean([r.travel_time for r in paths]))
    return mean / fastest_mean_s if fastest_mean_s > 0 else 1.0


def session_report(
    state: SessionState, planner: SessionPlanner, estimate: FloatArray, *, initial: FloatArray | None = None
) -> SessionReport:
    """Before/after figures of one session, planned on the session's spec version.

    Parameters
    ----------
    state
        The session (its tasks and best approved paths).
    planner
        The session's spec version on the planner workers (or in-process).
    estimate
        The learned weights (one per constraint, seconds per unit of violation).
    initial
        The weights the session started from, "before" (the version's, seconds per unit of
        violation); None: the rules as written (each constraint's ``initial``).

    Returns
    -------
    SessionReport
        ``time_ratio`` and ``entropy_ratio`` before and after (dimensionless, thesis 5.2.4:
        mean optimal duration over mean fastest duration; ``eta = H_G / H_G'``, eqs. 5.4-5.6),
        per task the path before and after (duration in s, violated rules, x/y in m) and
        whether it changed, and how many tasks converged.
    """
    constraints = planner.constraints().constraints
    tasks = list(state.config.tasks)
    w0 = np.array([c.initial for c in constraints], dtype=np.float64) if initial is None else initial
    before, after, fastest = planner.plan_batch(tasks, np.vstack([w0, estimate, np.zeros(planner.dim)]))
    eta_before, eta_after = planner.entropy_ratios(np.vstack([w0, estimate]))
    converged = sum(a.equivalent_to(best.result, tol=1e-6) for a, best in zip(after, state.best, strict=True))
    entropy = BeforeAfter(before=eta_before, after=eta_after)
    return assemble(
        state,
        constraints=constraints,
        before=before,
        after=after,
        fastest=fastest,
        entropy=entropy,
        converged=converged,
    )


def assemble(
    state: SessionState,
    *,
    constraints: list[ConstraintInfo],
    before: list[PlanResult],
    after: list[PlanResult],
    fastest: list[PlanResult],
    entropy: BeforeAfter,
    converged: int,
) -> SessionReport:
    """The report of the tasks' paths before, after and fastest (features in ``constraints``' terms)."""
    fast = float(np.mean([r.travel_time for r in fastest]))
    rows = [
        TaskReport(
            task_id=t.task_id,
            before=path_brief(b, constraints),
            after=path_brief(a, constraints),
            changed=not a.equivalent_to(b, tol=1e-6),
        )
        for t, b, a in zip(state.config.tasks, before, after, strict=True)
    ]
    return SessionReport(
        session_id=state.config.session_id,
        iteration=state.answers,
        time_ratio=BeforeAfter(before=_ratio(before, fast), after=_ratio(after, fast)),
        entropy_ratio=entropy,
        tasks=rows,
        tasks_converged=converged,
    )
