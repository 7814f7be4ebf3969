"""Tasks and robot assignments, ad-hoc plans, and learning sessions."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import numpy.typing as npt
from fastapi import APIRouter, Request, Response

from services.gateway.auth import Answerer, FleetAssigner, PlanUser, Reader, Starter, roles_doc
from services.gateway.bus import GatewayBus
from services.gateway.models import (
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
from services.gateway.params import LimitQuery, SessionAfterQuery, SessionIdPath, link_header, page_of
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts import revision as rv
from shared.contracts import store as st
from shared.contracts.base import validate
from shared.contracts.common import PAGE_DEFAULT, PAGE_MAX, ConstraintInfo, TaskMsg
from shared.errors import Forbidden, InvalidInput, NotFound, PlanningError
from shared.keys import check_id
from shared.learning import defaults
from shared.limits import at_most
from shared.maps.grid import PointOfInterest
from shared.planning.task import Pose, Task
from shared.roles import ACTIONS, DESCRIPTIONS, may
from shared.sessions.fleet import version_weights
from shared.sessions.views import path_view

router = APIRouter()


def correction_msg(c: CorrectionIn) -> ln.CorrectionMsg:
    """The bus form of a correction (arrays checked; problems named under ``correction``). ``of``
    belongs to a drawn sub-path: with ``via`` or ``edges`` it would be ignored, so it is refused."""
    if c.of is not None and c.drawn is None:
        raise InvalidInput(
            "correction.of",
            "of only with drawn (via points are joined under the weights path a was planned with; edges are a path)",
            c.of,
        )
    doc = {"via": c.via, "drawn": c.drawn, "of": c.of, "edges": c.edges}
    return validate(ln.CorrectionMsg, {k: v for k, v in doc.items() if v is not None}, ("correction",))


def resolve_task(
    bus: GatewayBus,
    map_hash: str,
    t: TaskIn,
    *,
    field: str,
    default_id: str,
    places: dict[str, dict[str, PointOfInterest]],
) -> Task:
    """One task from POI names (``from``/``to``, id ``from->to``) or poses (id ``default_id``);
    problems named under ``field`` (``tasks[2]``, ``assignments[0].task``)."""
    if t.from_ is not None or t.to is not None:
        if t.from_ is None or t.to is None or t.start is not None or t.goal is not None:
            raise InvalidInput(field, "either from and to (points of interest) or start and goal")
        if map_hash not in places:
            grid = bus.call(ops.MAP_GET, st.MapGet(map_hash=map_hash)).map.grid()
            places[map_hash] = {p.name: p for p in grid.points_of_interest}
        names = places[map_hash]
        for end, name in (("from", t.from_), ("to", t.to)):
            if name not in names:
                raise InvalidInput(f"{field}.{end}", "the name of one of the map's points of interest", name)
        a, b = names[t.from_], names[t.to]
        return Task(t.task_id or f"{t.from_}->{t.to}", Pose(a.x, a.y), Pose(b.x, b.y))
    if t.start is not None and t.goal is not None:
        s, g = t.start, t.goal
        return Task(t.task_id or default_id, Pose(s.x, s.y, s.heading, s.speed), Pose(g.x, g.y, g.heading, g.speed))
    raise InvalidInput(field, "either from and to (points of interest) or start and goal")


def resolve_tasks(
    bus: GatewayBus,
    map_hash: str,
    tasks: list[TaskIn],
    field: str = "tasks",
    places: dict[str, dict[str, PointOfInterest]] | None = None,
) -> list[Task]:
    """Tasks from POI names or poses (:func:`resolve_task`); ids of pose tasks default to ``task-<n>``.

    ``places`` caches each map's points of interest by name (one map fetch per map)."""
    places = {} if places is None else places
    return [
        resolve_task(bus, map_hash, t, field=f"{field}[{i}]", default_id=f"task-{i + 1}", places=places)
        for i, t in enumerate(tasks)
    ]


@contextmanager
def naming_tasks(given: Sequence[TaskIn], tasks: Sequence[Task], field: Callable[[int], str]) -> Iterator[None]:
    """A planning error about one of ``tasks`` names its field in the request: ``field(i)`` and the
    end to blame, as the caller wrote it (``tasks[2].from`` for a point of interest, ``.start``
    for a pose); the first task of that id where ids repeat. An invalid input about an end of a
    task given by points of interest (``tasks[0].goal``: a goal on its start) is named so too
    (``tasks[0].to``)."""
    try:
        yield
    except PlanningError as err:
        index = next((i for i, t in enumerate(tasks) if t.task_id == err.task_id), None)
        if index is not None and err.field is None:
            end = err.end
            if end is not None and given[index].from_ is not None:
                end = {"start": "from", "goal": "to"}.get(end, end)
            err.field = field(index) + ("" if end is None else f".{end}")
        raise
    except InvalidInput as err:
        for i, t in enumerate(given):
            for end, written in (("start", "from"), ("goal", "to")):
                if type(err) is InvalidInput and t.from_ is not None and err.field == f"{field(i)}.{end}":
                    raise InvalidInput(f"{field(i)}.{written}", err.expected or "a valid value", err.got) from None
        raise


@contextmanager
def naming_missing(field: str) -> Iterator[None]:
    """A :class:`NotFound` raised inside names ``field`` of the request (unless it names one)."""
    try:
        yield
    except NotFound as err:
        err.field = err.field or field
        raise


@router.put(
    "/fleet/assignments",
    tags=["fleet"],
    summary="Assign robots to tasks; they get their paths at once",
    description=roles_doc("fleet.assign")
    + " The whole document is validated (every task planned) before it replaces the stored one. A robot a"
    " session holds (until it is accepted or closed) may be assigned only its session task (409), and is sent"
    " nothing: it drives the session's paths until the session releases it. The reply counts the robots sent"
    " something (a new path, or the order to stop), names those told to stop and those a session holds.",
    response_model=AssignmentsReply,
)
def put_assignments(request: Request, body: Assignments, user: FleetAssigner) -> AssignmentsReply:
    bus: GatewayBus = request.app.state.bus
    at_most("assignments", "assignments", len(body.assignments), request.app.state.limits.assignments)
    doc = []
    versions: dict[str, st.SpecVersionMsg] = {}
    places: dict[str, dict[str, PointOfInterest]] = {}
    styles: dict[str, pl.StyleRef] = {}
    for i, a in enumerate(body.assignments):
        check_id(f"assignments[{i}].robot_id", a.robot_id)
        if a.spec_id not in versions:
            with naming_missing(f"assignments[{i}].spec_id"):
                versions[a.spec_id] = bus.version(check_id(f"assignments[{i}].spec_id", a.spec_id))
        task = resolve_task(
            bus,
            versions[a.spec_id].map_hash,
            a.task,
            field=f"assignments[{i}].task",
            default_id="task-1",
            places=places,
        )
        style = None
        if a.style is not None:  # the document as GET showed it: the style version it was assigned with
            if a.robot_type is not None:
                raise InvalidInput(f"assignments[{i}].style", "either robot_type (its latest style) or style, not both")
            with naming_missing(f"assignments[{i}].style"):
                style = style_ref(
                    bus,
                    check_id(f"assignments[{i}].style.robot_type", a.style.robot_type),
                    a.style.version,
                    a.style.control_set,
                )
        elif a.robot_type is not None:
            kind = check_id(f"assignments[{i}].robot_type", a.robot_type)
            if kind not in styles:
                with naming_missing(f"assignments[{i}].robot_type"):
                    styles[kind] = style_ref(bus, kind, None, "learned")
            style = styles[kind]
        doc.append(st.AssignmentMsg(robot_id=a.robot_id, spec_id=a.spec_id, task=TaskMsg.of(task), style=style))
    fleet = st.FleetDoc(assignments=doc)
    given = [a.task for a in body.assignments]
    with naming_tasks(given, [a.task.task() for a in doc], lambda i: f"assignments[{i}].task"):
        sent = bus.learner(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=fleet))  # plans, then stores
    return AssignmentsReply(
        assignments=doc,
        robots_updated=len(sent.sent) + len(sent.stopped),
        robots_stopped=sent.stopped,
        robots_held=sent.held,
    )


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
    at_most("tasks", "tasks", len(body.tasks), request.app.state.limits.tasks)
    v = bus.version(body.spec_id, body.version)
    style = None
    if body.robot_type is not None:
        style = style_ref(bus, check_id("robot_type", body.robot_type), None, body.control_set)
    planner = bus.planner(v.spec_id, v.version, style)
    table = planner.constraints().constraints
    w = plan_weights(body.weights, v, table)
    tasks = resolve_tasks(bus, v.map_hash, body.tasks)
    with naming_tasks(body.tasks, tasks, lambda i: f"tasks[{i}]"):
        [results] = planner.plan_batch(tasks, w[None, :])
    return PlanReply(
        spec_id=body.spec_id,
        version=v.version,
        robot_type=style.robot_type if style else None,
        style_version=style.version if style else None,
        control_set=style.control_set if style else None,
        weights=w.tolist(),
        constraints=table,
        paths=[path_view(r, table, cost=r.cost) for r in results],
    )


def plan_weights(
    given: list[float] | None, v: st.SpecVersionMsg, table: list[ConstraintInfo]
) -> npt.NDArray[np.float64]:
    """The weights a plan uses: those given (one per constraint), else the version's learned, else initial."""
    if given is not None:
        w = np.array(given, dtype=np.float64)
        if w.shape != (len(table),):
            raise InvalidInput("weights", f"{len(table)} weights, one per constraint", len(given))
        return w
    if v.weights is not None and len(v.weights) != len(table):
        return np.array([c.initial for c in table], dtype=np.float64)  # weights of another constraint table
    return version_weights(v, table)


def style_ref(bus: GatewayBus, robot_type: str, version: int | None, control_set: str) -> pl.StyleRef:
    """The robot type's style version (default: its latest) as planners take it."""
    found = bus.call(ops.STYLE_LIST, st.StyleList(robot_type=robot_type)).styles
    if not found:
        raise NotFound("robot type style", robot_type)
    if version is not None and version not in {s.version for s in found}:
        raise NotFound("robot type style", f"{robot_type}@{version}")
    chosen = version if version is not None else max(s.version for s in found)
    return pl.StyleRef(robot_type=robot_type, version=chosen, control_set=control_set)  # type: ignore[arg-type]


@router.post(
    "/sessions",
    tags=["sessions"],
    status_code=201,
    summary="Start a learning session (the reply carries the first query)",
    description=roles_doc("session.create")
    + " Strategies and their parameters: GET /strategies. Naming robots (they drive the approved"
    " paths) also needs fleet.assign (admin, fleet-manager).",
    response_model=ln.SessionView,
)
def create_session(request: Request, body: CreateSession, user: Starter) -> ln.SessionView:
    bus: GatewayBus = request.app.state.bus
    limits = request.app.state.limits
    at_most("tasks", "tasks", len(body.tasks), limits.tasks)
    for task_id, robots in body.robots.items():
        at_most(f"robots.{task_id[:40]}", "robots per task", len(robots), limits.robots_per_task)
    if any(body.robots.values()) and not may(user.role, "fleet.assign"):
        raise Forbidden(user.role, DESCRIPTIONS["fleet.assign"], ACTIONS["fleet.assign"])
    v = bus.version(body.spec_id, body.spec_version)
    tasks = resolve_tasks(bus, v.map_hash, body.tasks)
    style = None
    if body.robot_type is not None:
        style = style_ref(bus, check_id("robot_type", body.robot_type), None, "learned")
    req = ln.SessionCreate(
        session_id=body.session_id,
        spec_id=body.spec_id,
        spec_version=v.version,
        tasks=[TaskMsg.of(t) for t in tasks],
        robots=body.robots,
        strategy=body.strategy,
        role=user.role,
        policy=body.policy,
        subset=body.subset,
        budget=body.budget,
        seed=body.seed,
        p_hat=body.p_hat,
        eps=body.eps,
        cell_m=body.cell_m,
        lam=body.lam,
        publish=body.publish,
        style=style,
    )
    with naming_tasks(body.tasks, tasks, lambda i: f"tasks[{i}]"):
        return bus.learner(ops.SESSION_CREATE, req)


@router.get(
    "/sessions",
    tags=["sessions"],
    summary="Learning sessions, a page at a time",
    description=roles_doc("read")
    + f" Summaries in session id order, at most `limit` ({PAGE_DEFAULT} unless named, {PAGE_MAX} at most)."
    " The next page starts `after` the last session id of this one; while there is one, the reply's"
    ' `Link` header names it (`rel="next"`). A malformed `after` or a `limit` out of range is a 422.',
    response_model=list[ln.SessionSummary],
    responses=link_header("/sessions?after=ID&limit=N"),
)
async def list_sessions(
    request: Request,
    response: Response,
    user: Reader,
    limit: LimitQuery = PAGE_DEFAULT,
    after: SessionAfterQuery = None,
) -> list[ln.SessionSummary]:
    req = ln.SessionList(after=after, limit=limit + 1)  # one more: whether a next page follows
    found: list[ln.SessionSummary] = (await request.app.state.bus.alearner(ops.SESSION_LIST, req)).sessions
    return page_of(found, limit, "/sessions", lambda s: s.session_id, response)


@router.get(
    "/sessions/{session_id}/report",
    tags=["sessions"],
    summary="Time and entropy ratios (thesis 5.2.4) and each task's path, before and after the session",
    description=roles_doc("read"),
    response_model=rv.SessionReport,
)
def session_report(request: Request, session_id: SessionIdPath, user: Reader) -> rv.SessionReport:
    return request.app.state.bus.learner(ops.SESSION_REPORT, ln.SessionRef(session_id=session_id))  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}",
    tags=["sessions"],
    summary="Status, estimate and each task's best path (detail=true: each weight's interval too)",
    description=roles_doc("read"),
    response_model=ln.SessionView,
)
async def session_status(
    request: Request, session_id: SessionIdPath, user: Reader, detail: bool = False
) -> ln.SessionView:
    req = ln.SessionStatus(session_id=session_id, detail=detail)
    return await request.app.state.bus.alearner(ops.SESSION_STATUS, req)  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}/query",
    tags=["sessions"],
    summary="The pending query (null when done)",
    description=roles_doc("plan"),
    response_model=PendingQuery,
)
async def pending_query(request: Request, session_id: SessionIdPath, user: PlanUser) -> PendingQuery:
    s = await request.app.state.bus.alearner(ops.SESSION_STATUS, ln.SessionStatus(session_id=session_id))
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
async def answer(request: Request, session_id: SessionIdPath, body: AnswerIn, user: Answerer) -> ln.SessionView:
    if (body.choice is None) == (body.correction is None):
        raise InvalidInput("choice", "exactly one of choice and correction")
    if body.correction is not None:
        fix = ln.SessionCorrect(
            session_id=session_id, iteration=body.iteration, correction=correction_msg(body.correction), role=user.role
        )
        return await request.app.state.bus.alearner(ops.SESSION_CORRECT, fix)  # type: ignore[no-any-return]
    assert body.choice is not None
    req = ln.SessionAnswer(session_id=session_id, iteration=body.iteration, choice=body.choice, role=user.role)
    return await request.app.state.bus.alearner(ops.SESSION_ANSWER, req)  # type: ignore[no-any-return]
