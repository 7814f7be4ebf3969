"""Tasks and robot assignments, ad-hoc plans, and learning sessions."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter, Request

from services.gateway.auth import Accepter, Answerer, FleetAssigner, PlanUser, Reader, Starter, roles_doc
from services.gateway.bus import GatewayBus
from services.gateway.models import (
    AcceptIn,
    AnswerIn,
    Assignments,
    AssignmentsReply,
    CorrectionIn,
    CreateSession,
    PendingQuery,
    PlanIn,
    PlanReply,
    TaskIn,
)
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import validate
from shared.contracts.common import TaskMsg
from shared.errors import InvalidInput, NotFound
from shared.learning import defaults
from shared.maps.grid import OccupancyGrid
from shared.planning.task import Pose, Task
from shared.sessions.views import path_view

router = APIRouter()


def correction_msg(c: CorrectionIn) -> ln.CorrectionMsg:
    """The bus form of a correction (arrays checked; problems named under ``correction``)."""
    doc = {"via": c.via, "drawn": c.drawn, "of": c.of, "edges": c.edges}
    return validate(ln.CorrectionMsg, {k: v for k, v in doc.items() if v is not None}, ("correction",))


def resolve_tasks(bus: GatewayBus, map_hash: str, tasks: list[TaskIn], field: str = "tasks") -> list[Task]:
    """Tasks from POI names (``from``/``to``) or poses; ids default to ``from->to``."""
    grid: OccupancyGrid | None = None
    out = []
    for i, t in enumerate(tasks):
        if t.from_ is not None or t.to is not None:
            if t.from_ is None or t.to is None or t.start is not None or t.goal is not None:
                raise InvalidInput(f"{field}[{i}]", "either from and to (points of interest) or start and goal")
            if grid is None:
                grid = bus.call(ops.MAP_GET, st.MapGet(map_hash=map_hash)).map.grid()
            names = {p.name: p for p in grid.points_of_interest}
            for end, name in (("from", t.from_), ("to", t.to)):
                if name not in names:
                    raise InvalidInput(f"{field}[{i}].{end}", "the name of one of the map's points of interest", name)
            a, b = names[t.from_], names[t.to]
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


@router.put(
    "/fleet/assignments",
    tags=["fleet"],
    summary="Assign robots to tasks; they get their paths at once",
    description=roles_doc("fleet.assign"),
    response_model=AssignmentsReply,
)
def put_assignments(request: Request, body: Assignments, user: FleetAssigner) -> AssignmentsReply:
    bus: GatewayBus = request.app.state.bus
    doc = []
    versions: dict[str, st.SpecVersionMsg] = {}
    for i, a in enumerate(body.assignments):
        if a.spec_id not in versions:
            versions[a.spec_id] = bus.version(a.spec_id)
        [task] = resolve_tasks(bus, versions[a.spec_id].map_hash, [a.task], f"assignments[{i}].task")
        doc.append(st.AssignmentMsg(robot_id=a.robot_id, spec_id=a.spec_id, task=TaskMsg.of(task)))
    bus.call(ops.FLEET_PUT, st.FleetPut(name=defaults.FLEET_DOC, doc=st.FleetDoc(assignments=doc)))
    published = sum(bus.learner(ops.ROBOTS_REFRESH, ln.RobotsRefresh(spec_id=s)).robots for s in versions)
    return AssignmentsReply(assignments=doc, robots_updated=published)


@router.get(
    "/fleet/assignments",
    tags=["fleet"],
    summary="Current robot assignments",
    description=roles_doc("read"),
    response_model=st.FleetDoc,
)
def get_assignments(request: Request, user: Reader) -> st.FleetDoc:
    try:
        return request.app.state.bus.call(ops.FLEET_GET, st.FleetGet(name=defaults.FLEET_DOC)).doc  # type: ignore[no-any-return]
    except NotFound:
        return st.FleetDoc()


@router.post(
    "/plan",
    tags=["plan"],
    summary="Plan tasks through the planner pool (weights default to the spec's)",
    description=roles_doc("plan"),
    response_model=PlanReply,
)
def plan(request: Request, body: PlanIn, user: PlanUser) -> PlanReply:
    bus: GatewayBus = request.app.state.bus
    v = bus.version(body.spec_id, body.version)
    planner = bus.planner(v.spec_id, v.version)
    table = planner.constraints().constraints
    if body.weights is not None:
        w = np.array(body.weights, dtype=np.float64)
        if w.shape != (len(table),):
            raise InvalidInput("weights", f"{len(table)} weights, one per constraint", len(body.weights))
    elif v.weights is not None:
        w = np.array(v.weights, dtype=np.float64)
    else:
        w = np.array([c.initial for c in table], dtype=np.float64)
    tasks = resolve_tasks(bus, v.map_hash, body.tasks)
    [results] = planner.plan_batch(tasks, w[None, :])
    return PlanReply(
        spec_id=body.spec_id,
        version=v.version,
        weights=w.tolist(),
        constraints=table,
        paths=[path_view(r, table, cost=r.cost) for r in results],
    )


@router.post(
    "/sessions",
    tags=["sessions"],
    status_code=201,
    summary="Start a learning session (the reply carries the first query)",
    description=roles_doc("session.create") + " Strategies and their parameters: GET /strategies.",
    response_model=ln.SessionView,
)
def create_session(request: Request, body: CreateSession, user: Starter) -> ln.SessionView:
    bus: GatewayBus = request.app.state.bus
    v = bus.version(body.spec_id, body.spec_version)
    tasks = resolve_tasks(bus, v.map_hash, body.tasks)
    req = ln.SessionCreate(
        session_id=body.session_id,
        spec_id=body.spec_id,
        spec_version=v.version,
        tasks=[TaskMsg.of(t) for t in tasks],
        robots=body.robots,
        strategy=body.strategy,
        policy=body.policy,
        subset=body.subset,
        budget=body.budget,
        seed=body.seed,
        p_hat=body.p_hat,
        eps=body.eps,
        cell_m=body.cell_m,
        lam=body.lam,
        publish=body.publish,
    )
    return bus.learner(ops.SESSION_CREATE, req)


@router.get(
    "/sessions",
    tags=["sessions"],
    summary="Every learning session",
    description=roles_doc("read"),
    response_model=list[ln.SessionSummary],
)
def list_sessions(request: Request, user: Reader) -> list[ln.SessionSummary]:
    return request.app.state.bus.learner(ops.SESSION_LIST, ln.SessionList()).sessions  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}/report",
    tags=["sessions"],
    summary="Time and entropy ratios (thesis 5.2.4) and each task's path, before and after the session",
    description=roles_doc("read"),
    response_model=ln.SessionReport,
)
def session_report(request: Request, session_id: str, user: Reader) -> ln.SessionReport:
    return request.app.state.bus.learner(ops.SESSION_REPORT, ln.SessionRef(session_id=session_id))  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}",
    tags=["sessions"],
    summary="Status, estimate and each task's best path (detail=true: each weight's interval too)",
    description=roles_doc("read"),
    response_model=ln.SessionView,
)
def session_status(request: Request, session_id: str, user: Reader, detail: bool = False) -> ln.SessionView:
    req = ln.SessionStatus(session_id=session_id, detail=detail)
    return request.app.state.bus.learner(ops.SESSION_STATUS, req)  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}/query",
    tags=["sessions"],
    summary="The pending query (null when done)",
    description=roles_doc("plan"),
    response_model=PendingQuery,
)
def pending_query(request: Request, session_id: str, user: PlanUser) -> PendingQuery:
    s = request.app.state.bus.learner(ops.SESSION_STATUS, ln.SessionStatus(session_id=session_id))
    return PendingQuery(session_id=session_id, done=s.done, iteration=s.iteration, budget=s.budget, query=s.pending)


@router.post(
    "/sessions/{session_id}/answers",
    tags=["sessions"],
    summary="Answer the pending query: a choice (a, b, same; fine for one path) or a correction; the reply "
    "is the session with its next query",
    description=roles_doc("session.answer")
    + " Exactly one of `choice` and `correction`. 409 for a query not pending or a different answer to an answered"
    " one; an unexplained correction adds a proposed rule to the session's `proposals`.",
    response_model=ln.SessionView,
)
def answer(request: Request, session_id: str, body: AnswerIn, user: Answerer) -> ln.SessionView:
    if (body.choice is None) == (body.correction is None):
        raise InvalidInput("choice", "exactly one of choice and correction")
    if body.correction is not None:
        fix = ln.SessionCorrect(
            session_id=session_id, iteration=body.iteration, correction=correction_msg(body.correction)
        )
        return request.app.state.bus.learner(ops.SESSION_CORRECT, fix)  # type: ignore[no-any-return]
    assert body.choice is not None
    req = ln.SessionAnswer(session_id=session_id, iteration=body.iteration, choice=body.choice)
    return request.app.state.bus.learner(ops.SESSION_ANSWER, req)  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}/revised-spec",
    tags=["sessions"],
    summary="The revised specification: each rule learned, kept hard or made soft, in units and in words",
    description=roles_doc("read"),
    response_model=ln.Revision,
)
def revised_spec(request: Request, session_id: str, user: Reader) -> ln.Revision:
    return request.app.state.bus.learner(ops.SESSION_REVISION, ln.SessionRef(session_id=session_id))  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}/accept-preview",
    tags=["sessions"],
    summary="What accepting would do: the revision and every affected robot's path before and after",
    description=roles_doc("read") + " Accepting sends each robot exactly the path shown here.",
    response_model=ln.AcceptPreview,
)
def accept_preview(request: Request, session_id: str, user: Reader) -> ln.AcceptPreview:
    return request.app.state.bus.learner(ops.SESSION_PREVIEW, ln.SessionPreview(session_id=session_id))  # type: ignore[no-any-return]


@router.post(
    "/sessions/{session_id}/accept",
    tags=["sessions"],
    status_code=201,
    summary="Accept the revised specification as a new spec version; robots get the previewed paths",
    description=roles_doc("session.accept")
    + " With `iteration` (the previewed one), a session that changed since the preview is a 409.",
    response_model=st.SpecVersionMsg,
)
def accept(request: Request, session_id: str, user: Accepter, body: AcceptIn | None = None) -> st.SpecVersionMsg:
    req = ln.SessionAccept(session_id=session_id, author=user.name, iteration=body.iteration if body else None)
    return request.app.state.bus.learner(ops.SESSION_ACCEPT, req).version  # type: ignore[no-any-return]
