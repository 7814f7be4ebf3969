"""Robot types' driving styles (thesis chapter 8) and plans on their full and learned control sets."""

from __future__ import annotations

import math
import re
import secrets
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, File, Form, Query, Request, UploadFile
from fastapi.responses import JSONResponse

from services.gateway.auth import PlanUser, Reader, StyleWriter, roles_doc
from services.gateway.bus import GatewayBus
from services.gateway.guard import parse_json
from services.gateway.jobs import Status, StyleJob, StyleJobs
from services.gateway.models import (
    ComparePlanIn,
    CompareReply,
    ControlSetDrawing,
    DrawnPrimitive,
    PlansOnSet,
    StyleIn,
)
from services.gateway.params import JobIdPath, RobotTypePath, VersionQuery
from services.gateway.routes_sessions import naming_missing, plan_weights, resolve_tasks, style_ref
from services.gateway.uploads import uploads
from services.runtime import alive
from shared import keys
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts import store as st
from shared.control_sets.demonstrations import parse_demonstration_csv
from shared.control_sets.drawing import primitives
from shared.control_sets.style import DrivingStyle
from shared.errors import Conflict, Excerpt, FormatError, InvalidInput, PlanningError, PrefleetError
from shared.limits import DEFAULT_LIMITS, at_most
from shared.sessions.views import path_view

router = APIRouter()
LEARN_TIMEOUT_S = 600.0  # learning a style on the default 1 m neighbourhood takes minutes on a large map


@router.put(
    "/robot-types/{robot_type}/style",
    tags=["styles"],
    summary="Store a new driving style version of a robot type (its demonstrations, w_hat and control set)",
    description=roles_doc("style.write")
    + " The style JSON is what DrivingStyle.to_dict writes; every field is validated and an invalid one"
    " is named. Planners build the robot type's lattice from the new version on first use.",
    response_model=st.StyleVersionMsg,
)
def put_style(request: Request, robot_type: RobotTypePath, body: StyleIn, user: StyleWriter) -> st.StyleVersionMsg:
    bus: GatewayBus = request.app.state.bus
    req = st.StylePut(
        robot_type=robot_type,  # checked at the edge (RobotTypePath)
        style=body.style,
        author=user.name,
        message=body.message,
        base_version=body.base_version,
    )
    return bus.call(ops.STYLE_PUT, req)


def json_form(text: str | None, field: str) -> dict[str, Any] | None:
    """An optional JSON object given as a form field."""
    if text is None or not text.strip():
        return None
    try:
        doc = parse_json(text.encode("utf-8", "surrogatepass"), DEFAULT_LIMITS)
    except InvalidInput as exc:  # the parser's own words: what it found, or how deep it may nest
        if exc.got is None:
            raise InvalidInput(field, f"a JSON object nested at most {DEFAULT_LIMITS.json_depth} deep") from None
        raise InvalidInput(field, "a JSON object", Excerpt(f"invalid JSON: {exc.got}")) from None
    if not isinstance(doc, dict):
        raise InvalidInput(field, "a JSON object", type(doc).__name__)
    return doc


def learned_from(drives: int) -> str:
    """A learned style version's default message."""
    return f"learned from {drives} demonstration{'' if drives == 1 else 's'}"


DRIVE = re.compile(r"demonstrations\[(\d+)\]\.?(.*)")


def by_file(exc: InvalidInput | PlanningError, names: list[str]) -> PrefleetError:
    """A worker's error about ``demonstrations[i]`` named by the uploaded file of drive ``i``, as the
    gateway's own checks of the CSV files name it (``drive.csv:goal``)."""
    found = DRIVE.fullmatch(exc.field or "")
    if found is None or int(found[1]) >= len(names):
        return exc
    name, rest = names[int(found[1])], found[2]
    if isinstance(exc, PlanningError):
        named = PlanningError(
            exc.message.replace(f"demonstrations[{found[1]}]", name, 1), task_id=exc.task_id, end=exc.end
        )
        named.field = name
        return named
    return FormatError(name, rest or "file", exc.expected or "a drive to learn from", exc.got)


@router.post(
    "/robot-types/{robot_type}/style/demonstrations",
    tags=["styles"],
    summary="Learn and store a robot type's driving style from demonstrated drives (CSV t,x,y,heading,speed)",
    description=roles_doc("style.write")
    + " One CSV per drive, driven on the stored map `map_hash`. A planner worker estimates w_hat"
    " (eq. 8.11) and picks at most `k` connections per start (the MKSCS, eq. 8.14); the style is then"
    " stored as the robot type's next version. It must finish within 600 s. With `background=true`"
    " the request is checked, queued as a job and answered 202 with it (`Location: /style-jobs/{id}`);"
    " `GET /style-jobs/{id}` says when it is done and which version it stored, or why it failed.",
    response_model=st.StyleVersionMsg,
    responses={202: {"model": StyleJob, "description": "queued as a background job (background=true)"}},
)
def learn_from_demonstrations(
    request: Request,
    robot_type: RobotTypePath,
    *,
    demonstrations: Annotated[list[UploadFile], File()],
    map_hash: Annotated[str, Form(min_length=64, max_length=64)],
    user: StyleWriter,
    name: Annotated[str | None, Form(max_length=200)] = None,
    k: Annotated[int, Form(ge=1, le=10_000)] = 50,
    samples: Annotated[int, Form(ge=1, le=1000)] = 10,
    seed: Annotated[int, Form(ge=0, le=2**53)] = 1,
    neighbourhood: Annotated[str | None, Form()] = None,
    family: Annotated[str | None, Form()] = None,
    message: Annotated[str, Form(max_length=2000)] = "",
    base_version: Annotated[int | None, Form(ge=1, le=2**53)] = None,
    background: bool = False,
) -> st.StyleVersionMsg | JSONResponse:
    bus: GatewayBus = request.app.state.bus
    if len(demonstrations) > 50:
        raise InvalidInput("demonstrations", "at most 50 files", len(demonstrations))
    with uploads(request.app.state.limits) as up:
        names = [up.add(f"demonstrations[{i}]", f) for i, f in enumerate(demonstrations)]
        poses = [parse_demonstration_csv(up.text(n), n) for n in names]
    # every row goes to the worker in one bus request: more would be refused there as a "payload"
    at_most("demonstrations", "rows in all drives", sum(len(p) for p in poses), request.app.state.limits.drive_rows)
    with naming_missing("map_hash"):  # an unknown map is said now, not after the job was accepted
        bus.call(ops.MAP_GET, st.MapGet(map_hash=map_hash))
    if base_version is not None:  # minutes of learning would end in a conflict: refuse it now
        versions = [v.version for v in bus.call(ops.STYLE_LIST, st.StyleList(robot_type=robot_type)).styles]
        latest = max(versions, default=None)
        if base_version != latest:
            raise Conflict(st.stale_style(robot_type, base_version, latest), "base_version")
    req = pl.StyleLearn(
        name=name or robot_type,
        map_hash=map_hash,
        demonstrations=[np.asarray(p) for p in poses],
        k=k,
        samples=samples,
        seed=seed,
        neighbourhood=json_form(neighbourhood, "neighbourhood"),
        family=json_form(family, "family"),
    )

    def learn_and_store() -> st.StyleVersionMsg:
        # the worker learns while this request's token lives: a gateway that stops, dies or gives up
        # (the timeout) drops it, and the worker stops instead of learning for minutes for nobody
        owner = secrets.token_hex(8)
        try:
            with alive(bus.session, bus.cfg.site, keys.STYLE_JOB, owner):
                # one attempt: a worker that does not answer in time is not asked to repeat minutes of work elsewhere
                learn = req.model_copy(update={"owner": owner})
                style = bus.pool.call(ops.LEARN_STYLE, learn, timeout_s=LEARN_TIMEOUT_S, attempts=1).style
        except (InvalidInput, PlanningError) as exc:
            raise by_file(exc, names) from None
        put = st.StylePut(
            robot_type=robot_type,
            style=style,
            author=user.name,
            message=message or learned_from(len(poses)),
            base_version=base_version,
        )
        return bus.call(ops.STYLE_PUT, put)

    if not background:
        return learn_and_store()
    jobs: StyleJobs = request.app.state.style_jobs
    job = jobs.submit(robot_type, user.name, len(poses), learn_and_store)
    return JSONResponse(job.model_dump(), 202, headers={"Location": f"/style-jobs/{job.job_id}"})


@router.get(
    "/style-jobs",
    tags=["styles"],
    summary="Background style learning jobs kept by this gateway, newest first",
    description=roles_doc("read") + " The gateway keeps the last 100 finished jobs and forgets all on restart.",
    response_model=list[StyleJob],
)
def list_style_jobs(request: Request, user: Reader) -> list[StyleJob]:
    return request.app.state.style_jobs.list()  # type: ignore[no-any-return]


@router.get(
    "/style-jobs/{job_id}",
    tags=["styles"],
    summary="One background style learning job: queued, running, done (with the version stored) or failed",
    description=roles_doc("read")
    + " With `wait_s`, the answer comes once the job has ended or after that many seconds; with `status`"
    " too, once its status is another than that (`status=queued`: once it has started)."
    " A gateway that stops answers at once.",
    response_model=StyleJob,
)
async def get_style_job(
    request: Request,
    job_id: JobIdPath,
    user: Reader,
    wait_s: Annotated[float, Query(ge=0, le=60)] = 0.0,
    status: Annotated[Status | None, Query(description="the status the caller knows: wait until it changes")] = None,
) -> StyleJob:
    # awaited on the event loop: waits of every role hold none of the worker threads other routes run on
    return await request.app.state.style_jobs.wait(job_id, wait_s, status)  # type: ignore[no-any-return]


@router.get(
    "/robot-types",
    tags=["styles"],
    summary="Every robot type with a driving style: its latest version, w_hat, k, t-error",
    description=roles_doc("read"),
    response_model=list[st.StyleVersionMsg],
)
def list_styles(request: Request, user: Reader) -> list[st.StyleVersionMsg]:
    return request.app.state.bus.call(ops.STYLE_LIST, st.StyleList()).styles  # type: ignore[no-any-return]


@router.get(
    "/robot-types/{robot_type}/style",
    tags=["styles"],
    summary="A robot type's driving style (latest version, or ?version=N), the whole JSON",
    description=roles_doc("read"),
    response_model=st.StyleVersionMsg,
)
def get_style(
    request: Request, robot_type: RobotTypePath, user: Reader, version: VersionQuery | None = None
) -> st.StyleVersionMsg:
    req = st.StyleGet(robot_type=robot_type, version=version)  # robot_type checked at the edge
    return request.app.state.bus.call(ops.STYLE_GET, req)  # type: ignore[no-any-return]


@router.get(
    "/robot-types/{robot_type}/style/control-set",
    tags=["styles"],
    summary="A robot type's learned control set drawn: every connection's path from its start state",
    description=roles_doc("read")
    + " The latest style version, or ?version=N. Paths are in metres from the start state (x ahead, y to"
    " the left), with k, the t-error and the solver's gap as stored with the style.",
    response_model=ControlSetDrawing,
)
def control_set(
    request: Request, robot_type: RobotTypePath, user: Reader, version: VersionQuery | None = None
) -> ControlSetDrawing:
    stored = get_style(request, robot_type, user, version)
    style = DrivingStyle.from_dict(stored.style)  # spec_store validated it when it was written
    nb = style.neighbourhood
    gap, method = style.solver.get("gap"), style.solver.get("method")
    return ControlSetDrawing(
        robot_type=stored.robot_type,
        version=stored.version,
        name=style.name,
        k=style.k,
        connections=len(style.connections),
        t_error=style.t_error if math.isfinite(style.t_error) else None,
        gap=float(gap) if isinstance(gap, int | float) and math.isfinite(gap) else None,
        method=method if isinstance(method, str) else None,
        step_m=nb.step_m,
        speeds_mps=list(nb.speeds_mps),
        primitives=[
            DrawnPrimitive(
                start_heading_deg=45.0 * p.start_heading,
                start_speed_mps=nb.speeds_mps[p.start_speed],
                end_x_m=p.dx * nb.step_m,
                end_y_m=p.dy * nb.step_m,
                end_heading_deg=45.0 * p.end_heading,
                end_speed_mps=nb.speeds_mps[p.end_speed],
                points=np.round(p.points, 4).tolist(),
            )
            for p in primitives(style)
        ],
    )


@router.post(
    "/plan/compare",
    tags=["plan"],
    summary="Plan the same tasks on a robot type's full and learned control sets, with durations",
    description=roles_doc("plan")
    + " Both sets use the spec version's rules and weights (default: the version's); the full set is"
    " every feasible connection with the trajectory optimal for the style's w_hat.",
    response_model=CompareReply,
)
def compare(request: Request, body: ComparePlanIn, user: PlanUser) -> CompareReply:
    bus: GatewayBus = request.app.state.bus
    at_most("tasks", "tasks", len(body.tasks), request.app.state.limits.tasks)
    v = bus.version(body.spec_id, body.version)
    robot_type = keys.check_id("robot_type", body.robot_type)
    tasks = resolve_tasks(bus, v.map_hash, body.tasks)
    sets, table, w = [], None, None
    for control_set in ("full", "learned"):
        ref = style_ref(bus, robot_type, body.style_version, control_set)
        planner = bus.planner(v.spec_id, v.version, ref)
        reply = planner.constraints()
        table = reply.constraints
        w = plan_weights(body.weights, v, table) if w is None else w
        [results] = planner.plan_batch(tasks, w[None, :])
        paths = [path_view(r, table, cost=r.cost) for r in results]
        times = [p.travel_time for p in paths]
        sets.append(
            PlansOnSet(
                control_set=control_set,
                states=reply.stats.states,
                edges=reply.stats.edges,
                paths=paths,
                total_travel_time=sum(times) if all(math.isfinite(t) for t in times) else None,
            )
        )
    assert table is not None and w is not None
    style = bus.call(ops.STYLE_GET, st.StyleGet(robot_type=robot_type, version=ref.version))
    ratio = [
        b.travel_time / a.travel_time if a.travel_time > 0 and math.isfinite(a.travel_time * b.travel_time) else None
        for a, b in zip(sets[0].paths, sets[1].paths, strict=True)
    ]
    return CompareReply(
        spec_id=v.spec_id,
        version=v.version,
        robot_type=robot_type,
        style_version=ref.version,
        t_error=style.t_error,
        weights=w.tolist(),
        constraints=table,
        sets=sets,
        time_ratio=ratio,
    )
