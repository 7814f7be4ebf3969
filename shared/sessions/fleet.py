"""Robots assigned to a specification drive its latest version's optimal paths.

A robot assigned with a robot type's style version drives on that style's learned control-set
lattice (thesis chapter 8); the others on the version's own lattice.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from shared.contracts.common import ConstraintInfo
from shared.contracts.planner import StyleRef
from shared.contracts.store import AssignmentMsg, FleetDoc, SpecVersionMsg
from shared.errors import InvalidInput, PlanningError
from shared.planning.task import PlanResult
from shared.sessions.ports import Planners, RobotSink


def version_weights(version: SpecVersionMsg, table: Sequence[ConstraintInfo]) -> npt.NDArray[np.float64]:
    """The weights robots drive ``version`` with: each constraint's learned weight, or its written
    (initial) weight ``w0`` where the version learned none (thesis 5.2.2), seconds per unit of its
    feature, in the order of ``table`` (the version's constraints)."""
    return driven_weights(version.weights, table)


def driven_weights(learned: Sequence[float | None] | None, table: Sequence[ConstraintInfo]) -> npt.NDArray[np.float64]:
    """:func:`version_weights` from a version's ``weights`` alone (None: it learned none)."""
    learned = learned if learned is not None else [None] * len(table)
    if len(learned) != len(table):
        raise InvalidInput("weights", f"one weight per constraint of the version ({len(table)})", len(learned))
    return np.array([c.initial if w is None else w for c, w in zip(table, learned, strict=True)], dtype=np.float64)


def as_driven(learned: Sequence[float | None] | None, table: Sequence[ConstraintInfo]) -> list[ConstraintInfo]:
    """``table`` (a version's constraints) with each ``initial`` the weight robots drive that version
    with (:func:`driven_weights` of its ``learned`` weights): a session on a version that learned
    weights starts from them, and what it does not touch keeps them, instead of going back to the
    rules as written (``w0``). Weights in seconds per unit of each constraint's feature."""
    weights = driven_weights(learned, table)
    return [
        c if c.initial == w else c.model_copy(update={"initial": float(w)}) for c, w in zip(table, weights, strict=True)
    ]


def plan_assignments(doc: FleetDoc, version: SpecVersionMsg, planners: Planners) -> list[tuple[str, PlanResult]]:
    """Each robot assigned to ``version``'s spec with its optimal path under the version's weights
    (the written spec's ``w0`` when it has none yet, thesis 5.2.2), in the document's order; one
    batch per lattice (the version's own, or each robot type's style lattice).
    Raises the planner's error (a blocked start, an unreachable goal) for the first bad task."""
    chosen = [a for a in doc.assignments if a.spec_id == version.spec_id]
    out: dict[str, PlanResult] = {}
    for style in dict.fromkeys(a.style for a in chosen):
        group = [a for a in chosen if a.style == style]
        planner = planners.planner(version.spec_id, version.version, style)
        w = version_weights(version, planner.constraints().constraints)
        [results] = planner.plan_batch([a.task.task() for a in group], w[None, :])
        out.update((a.robot_id, r) for a, r in zip(group, results, strict=True))
    return [(a.robot_id, out[a.robot_id]) for a in chosen]


@dataclass
class Sent:
    """What robots were sent: a new path (``paths``) or the order to stop (``stops``), by robot id;
    a robot that drives its path already is in neither (``planned`` counts it). ``held``: the
    robots a session holds, by robot id with the session's id, which were sent nothing (they drive
    their session's paths until it releases them)."""

    planned: int = 0
    paths: list[str] = field(default_factory=list)
    stops: list[str] = field(default_factory=list)
    held: dict[str, str] = field(default_factory=dict)


@dataclass
class Planned:
    """A version's paths for the robots assigned to its spec (``paths``, in the document's order),
    and the robots whose tasks it cannot plan with why (``failed``); ``styles``: the robot type's
    driving style each robot's path is planned on (None: the version's own lattice)."""

    version: SpecVersionMsg
    paths: list[tuple[str, PlanResult]] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    styles: dict[str, StyleRef | None] = field(default_factory=dict)


def plan_fleet(doc: FleetDoc, version: SpecVersionMsg, planners: Planners) -> Planned:
    """Plan every robot assigned to ``version``'s spec (:func:`plan_assignments`), sending nothing.

    A version may make a task unplannable (a lattice whose footprint puts a start in a wall): that
    robot is in ``failed`` with the task's problem, and every other robot still gets its path (one
    bad task does not leave the fleet on the old rules). The planners' other errors (none of them
    about one task) pass through.
    """
    chosen = [a for a in doc.assignments if a.spec_id == version.spec_id]
    styles = {a.robot_id: a.style for a in chosen}
    try:
        return Planned(version, plan_assignments(doc, version, planners), styles=styles)
    except PlanningError:  # find the robots whose tasks cannot be planned, one distinct task at a time
        pass
    groups: dict[tuple[str, str], list[AssignmentMsg]] = {}
    for a in chosen:
        groups.setdefault((a.task.model_dump_json(), a.style.model_dump_json() if a.style else ""), []).append(a)
    results: dict[str, PlanResult] = {}
    out = Planned(version, styles=styles)
    for group in groups.values():
        try:
            [(_, r)] = plan_assignments(FleetDoc(assignments=group[:1]), version, planners)
        except PlanningError as err:
            why = f"spec {version.spec_id} version {version.version} cannot plan it: {err}"
            out.failed += [(a.robot_id, why) for a in group]
            continue
        results.update((a.robot_id, r) for a in group)
    out.paths = [(a.robot_id, results[a.robot_id]) for a in chosen if a.robot_id in results]
    return out


def send_planned(
    planned: Planned, robots: RobotSink, reason: str | None = None, held: Mapping[str, str] | None = None
) -> Sent:
    """Send each planned robot its path (an unchanged path is not re-sent) and tell each robot
    whose task cannot be planned to stop, ``reason`` saying why (default: the version), except the
    robots in ``held`` (robot id: the session holding it), which are sent nothing."""
    v = planned.version
    reason = reason or f"spec {v.spec_id} version {v.version}"
    held = held or {}
    out = Sent(planned=len(planned.paths))
    for robot_id, why in planned.failed:
        if robot_id in held:
            out.held[robot_id] = held[robot_id]
        elif robots.withdraw(robot_id, v.spec_id, v.version, why):
            out.stops.append(robot_id)
    for robot_id, r in planned.paths:
        if robot_id in held:
            out.held[robot_id] = held[robot_id]
        elif robots.publish(robot_id, v.spec_id, v.version, r, reason, style=planned.styles.get(robot_id)):
            out.paths.append(robot_id)
    return out


def replan_assignments(
    doc: FleetDoc,
    version: SpecVersionMsg,
    planners: Planners,
    robots: RobotSink,
    reason: str | None = None,
    *,
    held: Mapping[str, str] | None = None,
) -> Sent:
    """Plan every robot assigned to ``version``'s spec and send each its path (:func:`plan_fleet`,
    then :func:`send_planned`: a robot whose task the version cannot plan is told to stop, a robot
    in ``held`` is sent nothing); :class:`Sent` says who got what."""
    return send_planned(plan_fleet(doc, version, planners), robots, reason, held)
