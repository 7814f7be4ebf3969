"""A session request checked and turned into its configuration (the first step of thesis Algorithm 1).

Everything here reads (the spec version, its constraints, the planner's cost map) and nothing
writes: a request refused here leaves no trace.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from shared.contracts.learner import SessionCreate
from shared.contracts.store import AssignmentMsg
from shared.errors import InvalidInput
from shared.keys import check_id
from shared.learning import registry
from shared.learning import session as ls
from shared.planning.task import Task
from shared.sessions import cells
from shared.sessions.fleet import as_driven
from shared.sessions.ports import Planners, SpecSource


def session_config(
    req: SessionCreate, specs: SpecSource, planners: Planners, new_id: Callable[[], str]
) -> tuple[ls.SessionConfig, npt.NDArray[np.float64]]:
    """The configuration of the session ``req`` asks for, and its initial weights ``w0``.

    ``w0`` is the weights robots drive the version with: what an accepted session learned, and
    the specification's written weights (every rule as drawn) elsewhere; or the cost map's prior
    for the corrections strategy (thesis chapter 9). Raises :class:`InvalidInput` naming the field
    of a request that cannot start (duplicate task ids, a goal on its start, robots of no task, a
    robot named twice, a spec without rules, a robot type with the corrections strategy) and
    :class:`NotFound` for an unknown spec or version.
    """
    choice = registry.choose(
        req.strategy,
        policy=req.policy,
        budget=req.budget,
        seed=req.seed,
        subset=req.subset,
        eps=req.eps,
        p_hat=req.p_hat,
        publish=req.publish,
        cell_m=req.cell_m,
        lam=req.lam,
    )
    tasks = tuple(t.task() for t in req.tasks)
    if len({t.task_id for t in tasks}) != len(tasks):
        raise InvalidInput("tasks", "distinct task ids")
    for i, t in enumerate(tasks):
        if (t.start.x, t.start.y) == (t.goal.x, t.goal.y):
            raise InvalidInput(f"tasks[{i}].goal", "a goal apart from the start (else nothing to ask about)")
    unknown = set(req.robots) - {t.task_id for t in tasks}
    if unknown:
        raise InvalidInput("robots", "task ids of this session", sorted(unknown))
    seen: dict[str, str] = {}
    for task_id, robots in req.robots.items():  # a robot on two tasks would get both paths in turn
        for k, robot in enumerate(robots):
            if robot in seen:
                raise InvalidInput(f"robots.{task_id}[{k}]", f"each robot on one task (it drives {seen[robot]})", robot)
            seen[robot] = task_id
    sid = check_id("session_id", req.session_id or new_id())
    v = specs.version(req.spec_id, req.spec_version)
    check_fleet_robots(req.robots, {t.task_id: t for t in tasks}, v.spec_id, specs.assignments())
    planner = planners.planner(v.spec_id, v.version, req.style)
    table = as_driven(v.weights, planner.constraints().constraints)  # what robots drive v with: w0 unless learned
    if choice.cell_m is not None:  # learning from corrections needs no rules (thesis chapter 9)
        if req.style is not None:
            raise InvalidInput("robot_type", "none with the corrections strategy (it learns on the spec's lattice)")
        cells.check_base(table, v)
        planner = planners.planner(v.spec_id, v.version, cells_m=choice.cell_m)
        space = ls.cost_map_space(planner.cost_map())
        lower, upper = cells.bounds(space)
        table = []
    elif not table:
        raise InvalidInput("spec_id", "a specification with at least one rule to learn", req.spec_id)
    else:
        space = None
        lower, upper = np.array([c.lower for c in table]), np.array([c.upper for c in table])
    cfg = ls.SessionConfig(
        session_id=sid,
        spec_id=v.spec_id,
        spec_version=v.version,
        map_hash=v.map_hash,
        tasks=tasks,
        robots={k: tuple(r) for k, r in req.robots.items()},
        strategy=choice.name,
        budget=choice.budget,
        seed=choice.seed,
        lower=lower,
        upper=upper,
        eps=choice.eps,
        subset=choice.subset,
        p_hat=choice.p_hat,
        edge_violation=np.array([c.edge_violation for c in table]) if space is None else None,
        publish=choice.publish,
        style=req.style,
        cells_m=choice.cell_m,
        lam=choice.lam,
        cost_map=space,
    )
    w0 = np.array([c.initial for c in table], dtype=np.float64) if space is None else cells.prior(space)
    return cfg, w0


def check_fleet_robots(
    robots: dict[str, list[str]], tasks: dict[str, Task], spec_id: str, fleet: list[AssignmentMsg]
) -> None:
    """Refuse a session robot the fleet document assigns elsewhere (another task, or another spec's).

    The session would send it its approved paths and the next version of the fleet's spec its fleet
    task, in turn; one the fleet document assigns to the same task of the same spec is the
    session's to move (the accept previews it with the others).
    """
    assigned = {a.robot_id: a for a in fleet}
    for task_id, names in robots.items():
        t = tasks[task_id]
        for k, robot in enumerate(names):
            a = assigned.get(robot)
            if a is None:
                continue
            theirs = a.task.task()
            if a.spec_id != spec_id or (theirs.start, theirs.goal) != (t.start, t.goal):
                raise InvalidInput(
                    f"robots.{task_id}[{k}]",
                    "a robot the fleet document leaves free or assigns to this task "
                    f"(it drives {theirs.task_id} of spec {a.spec_id} there: assign it anew or name another)",
                    robot,
                )
