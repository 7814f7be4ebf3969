"""Robots assigned to a specification drive its latest version's optimal paths."""

from __future__ import annotations

import numpy as np

from shared.contracts.store import FleetDoc, SpecVersionMsg
from shared.sessions.ports import RobotSink, SessionPlanner


def replan_assignments(doc: FleetDoc, version: SpecVersionMsg, planner: SessionPlanner, robots: RobotSink) -> int:
    """Plan every robot assigned to ``version``'s spec under its weights (the written spec's ``w0``
    when it has none yet, thesis 5.2.2) and send each its path; returns how many were planned."""
    chosen = [a for a in doc.assignments if a.spec_id == version.spec_id]
    if not chosen:
        return 0
    table = planner.constraints().constraints
    w = (
        np.array(version.weights, dtype=np.float64)
        if version.weights is not None
        else np.array([c.initial for c in table], dtype=np.float64)
    )
    [results] = planner.plan_batch([a.task.task() for a in chosen], w[None, :])
    reason = f"spec {version.spec_id} version {version.version}"
    for a, r in zip(chosen, results, strict=True):
        robots.publish(a.robot_id, version.spec_id, version.version, r, reason)
    return len(chosen)
