"""The operator terminal (static page), who-am-I, server push and fleet views."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import RedirectResponse, StreamingResponse

from services.gateway.auth import ANY_ROLE, AnyRole, roles_doc
from services.gateway.bus import GatewayBus

STATIC_DIR = Path(__file__).with_name("static")
router = APIRouter()


@router.get("/", include_in_schema=False)
def index() -> RedirectResponse:
    return RedirectResponse("/ui/")


@router.get("/whoami", tags=["auth"], summary="The token's user name and role", description=roles_doc(ANY_ROLE))
def whoami(user: AnyRole) -> dict[str, str]:
    return {"name": user.name, "role": user.role}


@router.get(
    "/events",
    tags=["push"],
    summary="Server-Sent Events: session, robot and spec changes as they happen",
    description=roles_doc(ANY_ROLE)
    + " Events: hello, session {session_id, what, iteration, done, pending}, robot {robot_id, spec_id,"
    " spec_version, task_id, duration_s, reason, poses}, spec {spec_id, version}, resync.",
    response_class=StreamingResponse,
)
def events(request: Request, user: AnyRole) -> StreamingResponse:
    bus: GatewayBus = request.app.state.bus
    return StreamingResponse(
        bus.hub.stream({"name": user.name, "role": user.role}),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
    )


@router.get(
    "/fleet/robots",
    tags=["fleet"],
    summary="The last path sent to each robot (spec version, duration, positions)",
    description=roles_doc(ANY_ROLE),
)
def robots(request: Request, user: AnyRole) -> dict[str, Any]:
    return dict(request.app.state.bus.learner("robots/paths", {}))
