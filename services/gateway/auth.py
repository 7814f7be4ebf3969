"""Bearer-token authentication and the role check of every route (actions of :mod:`shared.roles`).

A route needs the action of its ``require(action)`` dependency (:data:`CHECKS` maps each check
to its action). :mod:`services.gateway.guard` checks the token and the role from this before
the body is read, so that no request without a valid token ever gets a body error.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from services.gateway.config import GatewayConfig, Principal
from shared.errors import Forbidden
from shared.roles import ACTIONS, DESCRIPTIONS

bearer = HTTPBearer(auto_error=False, description="A token from the gateway's token file")


class Unauthorized(Exception):
    """No token, or a token the gateway does not know (401)."""


CHECKS: dict[Callable[..., Awaitable[Principal]], str] = {}


def bearer_token(authorization: str | None) -> str:
    """The token of an ``Authorization: Bearer <token>`` header ("" for none or another scheme)."""
    scheme, _, token = (authorization or "").partition(" ")
    return token.strip() if scheme.lower() == "bearer" else ""


def authorize(config: GatewayConfig, authorization: str | None, action: str) -> Principal:
    """The principal of an ``Authorization: Bearer <token>`` header allowed to take ``action``."""
    token = bearer_token(authorization)
    principal = config.lookup(token) if token else None
    if principal is None:
        raise Unauthorized()
    roles = ACTIONS[action]
    if principal.role not in roles:
        raise Forbidden(principal.role, DESCRIPTIONS[action], roles)
    return principal


def require(action: str) -> Callable[..., Awaitable[Principal]]:
    """A dependency admitting only the roles that may take ``action`` (``async``: a check that
    does no I/O runs on the event loop, not on a thread of the pool)."""

    async def check(
        request: Request, cred: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]
    ) -> Principal:
        header = f"{cred.scheme} {cred.credentials}" if cred is not None else None
        return authorize(request.app.state.config, header, action)

    CHECKS[check] = action
    return check


def roles_doc(action: str) -> str:
    return f"Roles: {', '.join(ACTIONS[action])} ({DESCRIPTIONS[action]})."


Reader = Annotated[Principal, Depends(require("read"))]
MapWriter = Annotated[Principal, Depends(require("map.write"))]
SpecWriter = Annotated[Principal, Depends(require("spec.write"))]
FleetAssigner = Annotated[Principal, Depends(require("fleet.assign"))]
StyleWriter = Annotated[Principal, Depends(require("style.write"))]
Accepter = Annotated[Principal, Depends(require("session.accept"))]
PlanUser = Annotated[Principal, Depends(require("plan"))]
Starter = Annotated[Principal, Depends(require("session.create"))]
Answerer = Annotated[Principal, Depends(require("session.answer"))]
Modifier = Annotated[Principal, Depends(require("session.modify"))]
Closer = Annotated[Principal, Depends(require("session.close"))]
