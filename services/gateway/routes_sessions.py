"""Tasks and robot assignments, ad-hoc plans, and learning sessions."""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter, Request

from services.gateway.auth import (
    ANSWERERS,
    ANY_ROLE,
    MANAGERS,
    OPERATORS,
    Answerer,
    AnyRole,
    Manager,
    Operator,
    roles_doc,
)
from services.gateway.bus import GatewayBus
from services.gateway.models import AnswerIn, Assignments, CreateSession, PlanIn, TaskIn
from services.learner.views import path_summary
from shared.errors import InvalidInput, NotFound
from shared.maps.grid import OccupancyGrid
from shared.planning.task import Pose, Task
from shared.wire import grid_from_wire, task_to_wire

router = APIRouter()


def resolve_tasks(bus: GatewayBus, map_hash: str, tasks: list[TaskIn], field: str = "tasks") -> list[Task]:
    """Tasks from POI names (``from``/``to``) or poses; ids default to ``from->to``."""
    grid: OccupancyGrid | None = None
    out = []
    for i, t in enumerate(tasks):
        if t.from_ is not None or t.to is not None:
            if t.from_ is None or t.to is None or t.start is not None or t.goal is not None:
                raise InvalidInput(f"{field}[{i}]", "either from and to (points of interest) or start and goal")
            if grid is None:
                grid = grid_from_wire(bus.store("map/get", {"map_hash": map_hash})["map"])
            try:
                a, b = grid.poi(t.from_), grid.poi(t.to)
            except Exception as exc:
                raise InvalidInput(f"{field}[{i}]", "names of the map's points of interest", (t.from_, t.to)) from exc
            out.append(Task(t.task_id or f"{t.from_}->{t.to}", Pose(a.x, a.y), Pose(b.x, b.y)))
        elif t.start is not None and t.goal is not None:
            s, g = t.start, t.goal
            out.append(
                Task(
                    t.task_id or f"task-{i + 1}", Pose(s.x, s.y, s.heading, s.speed), Pose(g.x, g.y, g.heading, g.speed)
                )
            )
        else:
            raise InvalidInput(f"{field}[{i}]", "either from and to (points of interest) or start and goal")
    return out


def _version(bus: GatewayBus, spec_id: str, version: int | None = None) -> dict[str, Any]:
    return dict(bus.store("spec/get", {"spec_id": spec_id, **({"version": version} if version else {})})["version"])


@router.put(
    "/fleet/assignments",
    tags=["fleet"],
    summary="Assign robots to tasks; they get their paths at once",
    description=roles_doc(MANAGERS),
)
def put_assignments(request: Request, body: Assignments, user: Manager) -> dict[str, Any]:
    bus: GatewayBus = request.app.state.bus
    doc = []
    for i, a in enumerate(body.assignments):
        v = _version(bus, a.spec_id)
        [task] = resolve_tasks(bus, v["map_hash"], [a.task], f"assignments[{i}].task")
        doc.append({"robot_id": a.robot_id, "spec_id": a.spec_id, "task": task_to_wire(task)})
    bus.store("fleet/put", {"name": "default", "doc": {"assignments": doc}})
    published = sum(bus.learner("robots/refresh", {"spec_id": s})["robots"] for s in {a["spec_id"] for a in doc})
    return {"assignments": doc, "robots_updated": published}


@router.get("/fleet/assignments", tags=["fleet"], summary="Current robot assignments", description=roles_doc(ANY_ROLE))
def get_assignments(request: Request, user: AnyRole) -> dict[str, Any]:
    try:
        return dict(request.app.state.bus.store("fleet/get", {"name": "default"})["doc"])
    except NotFound:
        return {"assignments": []}


@router.post(
    "/plan",
    tags=["plan"],
    summary="Plan tasks through the planner pool (weights default to the spec's)",
    description=roles_doc(OPERATORS),
)
def plan(request: Request, body: PlanIn, user: Operator) -> dict[str, Any]:
    bus: GatewayBus = request.app.state.bus
    v = _version(bus, body.spec_id, body.version)
    features = bus.features(v["map_hash"], body.spec_id, v["version"])
    if body.weights is not None:
        w = np.array(body.weights, dtype=np.float64)
        if w.shape != (features.dim,):
            raise InvalidInput("weights", f"{features.dim} weights, one per constraint", len(body.weights))
    else:
        w = np.array(v["weights"]) if v["weights"] is not None else features.initial_weights()
    tasks = resolve_tasks(bus, v["map_hash"], body.tasks)
    [results] = bus.planner(v["map_hash"], body.spec_id, v["version"], features.dim).plan_batch(tasks, w[None, :])
    return {
        "spec_id": body.spec_id,
        "version": v["version"],
        "weights": w.tolist(),
        "constraints": [c.label for c in features.constraints],
        "paths": [{**path_summary(r, features), "cost": r.cost} for r in results],
    }


@router.post(
    "/sessions",
    tags=["sessions"],
    status_code=201,
    summary="Start a learning session",
    description=roles_doc(OPERATORS),
)
def create_session(request: Request, body: CreateSession, user: Operator) -> dict[str, Any]:
    bus: GatewayBus = request.app.state.bus
    v = _version(bus, body.spec_id, body.spec_version)
    tasks = resolve_tasks(bus, v["map_hash"], body.tasks)
    return bus.learner(
        "session/create",
        {
            "session_id": body.session_id,
            "spec_id": body.spec_id,
            "spec_version": v["version"],
            "tasks": [task_to_wire(t) for t in tasks],
            "robots": body.robots,
            "strategy": body.strategy,
            "policy": body.policy,
            "subset": body.subset,
            "budget": body.budget,
            "seed": body.seed,
            "p_hat": body.p_hat,
        },
    )


@router.get("/sessions", tags=["sessions"], summary="Every learning session", description=roles_doc(ANY_ROLE))
def list_sessions(request: Request, user: AnyRole) -> list[dict[str, Any]]:
    return list(request.app.state.bus.learner("session/list", {})["sessions"])


@router.get(
    "/sessions/{session_id}/report",
    tags=["sessions"],
    summary="Time and entropy ratios (thesis 5.2.4) and each task's path, before and after the session",
    description=roles_doc(ANY_ROLE),
)
def session_report(request: Request, session_id: str, user: AnyRole) -> dict[str, Any]:
    return dict(request.app.state.bus.learner("session/report", {"session_id": session_id}))


@router.get(
    "/sessions/{session_id}",
    tags=["sessions"],
    summary="Status, estimate and each task's best path",
    description=roles_doc(ANY_ROLE),
)
def session_status(request: Request, session_id: str, user: AnyRole) -> dict[str, Any]:
    return request.app.state.bus.learner("session/status", {"session_id": session_id})  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}/query",
    tags=["sessions"],
    summary="The pending query (null when done)",
    description=roles_doc(OPERATORS),
)
def pending_query(request: Request, session_id: str, user: Operator) -> dict[str, Any]:
    status = request.app.state.bus.learner("session/query", {"session_id": session_id})
    return {
        "session_id": session_id,
        "done": status["done"],
        "iteration": status["iteration"],
        "budget": status["budget"],
        "query": status["pending"],
    }


@router.post(
    "/sessions/{session_id}/answers",
    tags=["sessions"],
    summary="Answer the pending query: a, b or same (409 for a query not pending)",
    description=roles_doc(ANSWERERS),
)
def answer(request: Request, session_id: str, body: AnswerIn, user: Answerer) -> dict[str, Any]:
    return request.app.state.bus.learner(  # type: ignore[no-any-return]
        "session/answer", {"session_id": session_id, "iteration": body.iteration, "choice": body.choice}
    )


@router.get(
    "/sessions/{session_id}/revised-spec",
    tags=["sessions"],
    summary="The revised specification: each rule's learned weight and whether it became soft",
    description=roles_doc(ANY_ROLE),
)
def revised_spec(request: Request, session_id: str, user: AnyRole) -> dict[str, Any]:
    s = request.app.state.bus.learner("session/status", {"session_id": session_id})
    broken = {label for p in s["best"] for label in p["violations"]}
    n = len(s["constraints"])
    intervals = s.get("intervals") or [None] * n
    posterior = s.get("posterior") or {}
    spread = posterior.get("std") or [None] * n
    rules = [
        {
            "constraint": label,
            "sign": "penalty" if sign > 0 else "reward",
            "weight": w,
            "interval": interval,
            "posterior_std": sd,
            "soft": label in broken if sign > 0 else None,
        }
        for label, sign, w, interval, sd in zip(
            s["constraints"], s["signs"], s["estimate"], intervals, spread, strict=True
        )
    ]
    return {
        "session_id": session_id,
        "spec_id": s["spec_id"],
        "spec_version": s["spec_version"],
        "iteration": s["iteration"],
        "strategy": s["strategy"],
        "conflicts": s.get("conflicts", []),
        "regions": s.get("regions", []),
        "rules": rules,
    }


@router.post(
    "/sessions/{session_id}/accept",
    tags=["sessions"],
    status_code=201,
    summary="Accept the revised specification as a new spec version (robots get the new paths)",
    description=roles_doc(MANAGERS),
)
def accept(request: Request, session_id: str, user: Manager) -> dict[str, Any]:
    return dict(
        request.app.state.bus.learner("session/accept", {"session_id": session_id, "author": user.name})["version"]
    )
