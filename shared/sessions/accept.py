"""What accepting a session does, computed before it is done: the revision and each robot's new path.

The preview plans every affected robot's task under the weights of the version it drives now
and under the revised weights; accepting writes those weights as a new version and sends each
robot exactly the path the preview showed (a session changed since its preview is a conflict).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from shared.contracts.common import ConstraintInfo
from shared.contracts.revision import AcceptPreview, PathBrief, RegionView, Revision, RobotPreview
from shared.contracts.store import AssignmentMsg, SpecVersionMsg
from shared.learning import session as ls
from shared.learning.approved import keep_approved
from shared.learning.balanced import balanced_weights
from shared.learning.deterministic import answer_intervals
from shared.learning.feasible import FeasibleSetLP
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult, Task
from shared.sessions.fleet import version_weights
from shared.sessions.ports import SessionPlanner
from shared.sessions.revision import outcomes, revised_weights, touched
from shared.sessions.views import strategy_of


def revision_of(
    state: ls.SessionState,
    constraints: list[ConstraintInfo],
    learned: dict[str, Any],
    planner: Planner | None = None,
) -> Revision:
    """The revision of a session: the most conservative weights its answers allow.

    Whatever the strategy, what is written is
    :func:`~shared.learning.balanced.balanced_weights` of the answers that count (the most
    conservative weights, sharing what an answer allows among the rules it bounds together): a
    rule is only as soft as some answer requires, and one no answer touched stays as written. A
    probabilistic strategy's estimate can pick, for a task, a path nobody was shown (its
    posterior spreads over weights no answer ruled out); its posterior is reported beside.
    With ``planner`` the weights also keep every task's approved path its cheapest
    (:func:`~shared.learning.approved.keep_approved`), so that accepting sends the session's
    robots the paths the operator approved, not paths nobody was shown.
    """
    initial = np.array([c.initial for c in constraints], dtype=np.float64)
    lp = FeasibleSetLP(state.config.lower, state.config.upper)  # one LP: its solves are remembered
    changed = touched(state)
    weights = revised_weights(state, balanced_weights(state, changed, lp), initial)
    if planner is not None:
        weights = keep_approved(state, weights, changed, planner, lp=lp)
    posterior = learned.get("posterior")
    intervals = learned.get("intervals") or answer_intervals(state, lp).tolist()
    per_constraint, per_rule = outcomes(
        state,
        constraints,
        weights,
        intervals=intervals,
        spread=posterior["std"] if posterior else None,
    )
    cfg = state.config
    return Revision(
        session_id=cfg.session_id,
        spec_id=cfg.spec_id,
        spec_version=cfg.spec_version,
        iteration=state.answers,
        strategy=strategy_of(cfg),
        ended_because=state.ended_because,
        conflicts=list(learned.get("conflicts", [])),
        weights=weights.tolist(),
        constraints=per_constraint,
        rules=per_rule,
        regions=[RegionView.model_validate(r, strict=False) for r in learned.get("regions", [])],
    )


def written_weights(
    revised: Sequence[float], table: Sequence[ConstraintInfo], learned: Sequence[float | None] | None
) -> list[float | None]:
    """What accepting stores per constraint: the revised weight (seconds per unit of its feature)
    where it differs from the constraint's ``initial`` or the base version had learned one, and None
    (not learned: its written weight applies) where the base had none and the revision keeps it.

    ``table`` is the session's (each ``initial`` the weight robots drove the base with). A version's
    diff then names the weights the session changed, not every constraint of the specification.
    """
    base = list(learned) if learned is not None else [None] * len(table)
    return [
        float(w) if b is not None or abs(w - c.initial) > 1e-9 * max(abs(w), abs(c.initial), 1.0) else None
        for w, b, c in zip(revised, base, table, strict=True)
    ]


def affected_robots(
    state: ls.SessionState, assignments: list[AssignmentMsg], held: Mapping[str, str] | None = None
) -> list[tuple[str, Task]]:
    """The robots assigned to the session's spec in the fleet document, then the session's own;
    not those another session holds (``held``: robot id to the session holding it)."""
    cfg = state.config
    theirs = {r for r, sid in (held or {}).items() if sid != cfg.session_id}
    out = [(a.robot_id, a.task.task()) for a in assignments if a.spec_id == cfg.spec_id and a.robot_id not in theirs]
    assigned = {r for r, _ in out}
    for task in cfg.tasks:
        out += [(r, task) for r in cfg.robots.get(task.task_id, ()) if r not in assigned]
        assigned |= set(cfg.robots.get(task.task_id, ()))
    return out


def _brief(r: PlanResult, constraints: list[ConstraintInfo]) -> PathBrief:
    broken = [constraints[i].rule_name for i in np.nonzero(r.phi > 0)[0] if constraints[i].sign > 0]
    return PathBrief(travel_time=float(r.travel_time), violations=broken, poses=np.round(r.poses[:, :2], 3).tolist())


def preview_of(
    revision: Revision,
    version: SpecVersionMsg,
    planner: SessionPlanner,
    robots: list[tuple[str, Task]],
    held: Mapping[str, str] | None = None,
) -> tuple[AcceptPreview, list[tuple[str, PlanResult]]]:
    """The preview, and each robot's new path as it will be sent (``held``: the robots on the spec
    another session holds, which are sent nothing)."""
    constraints = planner.constraints().constraints
    now = version_weights(version, constraints)
    rows: list[RobotPreview] = []
    sends: list[tuple[str, PlanResult]] = []
    if robots:
        tasks = [t for _, t in robots]
        before, after = planner.plan_batch(tasks, np.vstack([now, np.array(revision.weights)]))
        for (robot, task), b, a in zip(robots, before, after, strict=True):
            changed = not a.equivalent_to(b, tol=1e-6)
            rows.append(
                RobotPreview(
                    robot_id=robot,
                    task_id=task.task_id,
                    before=_brief(b, constraints),
                    after=_brief(a, constraints),
                    changed=changed,
                )
            )
            sends.append((robot, a))
    return AcceptPreview(revision=revision, robots=rows, held=dict(held or {})), sends
