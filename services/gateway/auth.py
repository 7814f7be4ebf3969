"""Bearer-token authentication and the role check of every route (actions of :mod:`shared.roles`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from services.gateway.config import GatewayConfig, Principal
from shared.errors import Forbidden
from shared.roles import ACTIONS, DESCRIPTIONS

bearer = HTTPBearer(auto_error=False, description="A token from the gateway's token file")


class Unauthorized(Exception):
    """No token, or a token the gateway does not know (401)."""


def require(action: str) -> Callable[..., Principal]:
    """A dependency admitting only the roles that may take ``action``."""
    roles = ACTIONS[action]

    def check(request: Request, cred: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]) -> Principal:
        config: GatewayConfig = request.app.state.config
        if cred is None or cred.scheme.lower() != "bearer":
            raise Unauthorized()
        principal = config.lookup(cred.credentials)
        if principal is None:
            raise Unauthorized()
        if principal.role not in roles:
            raise Forbidden(principal.role, DESCRIPTIONS[action], roles)
        return principal

    return check


def roles_doc(action: str) -> str:
    return f"Roles: {', '.join(ACTIONS[action])} ({DESCRIPTIONS[action]})."


Reader = Annotated[Principal, Depends(require("read"))]
MapWriter = Annotated[Principal, Depends(require("map.write"))]
SpecWriter = Annotated[Principal, Depends(require("spec.write"))]
FleetAssigner = Annotated[Principal, Depends(require("fleet.assign"))]
Accepter = Annotated[Principal, Depends(require("session.accept"))]
PlanUser = Annotated[Principal, Depends(require("plan"))]
Starter = Annotated[Principal, Depends(require("session.create"))]
Answerer = Annotated[Principal, Depends(require("session.answer"))]
Modifier = Annotated[Principal, Depends(require("session.modify"))]
