"""The operator terminal (static page), who-am-I, strategies, server push and fleet views."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, RedirectResponse, StreamingResponse

from services.gateway.auth import Reader, bearer_token, roles_doc
from services.gateway.bus import GatewayBus
from services.gateway.models import FleetRobot, FleetRobots, Me, RobotHeard
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.learning import registry
from shared.roles import actions_of

STATIC_DIR = Path(__file__).with_name("static")
# the page's own paths under /ui/ (static files are elsewhere)
VIEWS = ("specs", "sessions", "robots", "sites", "styles")
router = APIRouter()


@router.get("/", include_in_schema=False)
def index() -> RedirectResponse:
    return RedirectResponse("/ui/")


def page() -> FileResponse:
    """The terminal's page for a view's URL (``/ui/specs/<id>/v/<n>``, ``/ui/sessions/<id>``, ...):
    the page reads the view from its URL, so a reload or a shared link opens that view."""
    return FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-cache"})


for _view in VIEWS:
    router.add_api_route(f"/ui/{_view}", page, include_in_schema=False)
    router.add_api_route(f"/ui/{_view}/{{rest:path}}", page, include_in_schema=False)


@router.get(
    "/whoami",
    tags=["auth"],
    summary="The token's user name, role and what it may do",
    description=roles_doc("read"),
    response_model=Me,
)
def whoami(user: Reader) -> Me:
    return Me(name=user.name, role=user.role, actions=actions_of(user.role))


@router.get(
    "/strategies",
    tags=["sessions"],
    summary="The learning strategies, their parameters and defaults",
    description=roles_doc("read"),
    response_model=list[ln.StrategyInfo],
)
def strategies(user: Reader) -> list[ln.StrategyInfo]:
    return list(registry.STRATEGIES)


@router.get(
    "/events",
    tags=["push"],
    summary="Server-Sent Events: session, robot and spec changes as they happen",
    description=roles_doc("read")
    + " Events: hello (who you are, and which fleet services answer), session (a SessionNotice: what"
    " changed and the session's new state), robot (a RobotNotice), robot-status (robots reported their"
    " status: {robots: [{robot_id, status: RobotStatus, status_age_s}]}, the reports heard in the last"
    " half second), spec (a SpecAnnouncement), service"
    " (a fleet service stopped or started answering: {services: {learner: bool, ...}}), resync (events"
    " were dropped: fetch the state again), revoked (the gateway's tokens were reloaded and this token"
    " was removed or given another role: the stream ends; connect again).",
    response_class=StreamingResponse,
)
def events(request: Request, user: Reader) -> StreamingResponse:
    bus: GatewayBus = request.app.state.bus
    return StreamingResponse(
        bus.hub.stream(
            {"name": user.name, "role": user.role, "services": bus.ready()},
            bearer_token(request.headers.get("authorization")),
            user,
        ),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
    )


@router.get(
    "/fleet/robots",
    tags=["fleet"],
    summary="Each robot: the last path sent to it and the last status it reported (where it is, its age)",
    description=roles_doc("read")
    + " A robot's status (RobotStatus, what it put on robots/<robot>/status) comes with its age in seconds;"
    " both are null for a robot the gateway has not heard since it started. Robots heard but sent no path"
    " are listed in without_path.",
    response_model=FleetRobots,
)
def robots(request: Request, user: Reader) -> FleetRobots:
    bus: GatewayBus = request.app.state.bus
    paths: ln.RobotPathsReply = bus.learner(ops.ROBOTS_PATHS, ln.RobotPaths())
    heard = bus.statuses.last()
    sent = []
    for r in paths.robots:
        status, age = heard.pop(r.robot_id, (None, None))
        sent.append(FleetRobot(**dict(r), status=status, status_age_s=age))
    others = [RobotHeard(robot_id=k, status=s, status_age_s=a) for k, (s, a) in sorted(heard.items())]
    return FleetRobots(robots=sent, without_path=others)
