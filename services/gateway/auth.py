"""Bearer-token authentication and role checks, as FastAPI dependencies."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from services.gateway.config import GatewayConfig, Principal

bearer = HTTPBearer(auto_error=False, description="A token from the gateway's token file")

ANY_ROLE = ("admin", "fleet-manager", "operator", "viewer")
MANAGERS = ("admin", "fleet-manager")
OPERATORS = ("admin", "fleet-manager", "operator")
ANSWERERS = ("admin", "operator")


class Unauthorized(Exception):
    """No token, or a token the gateway does not know (401)."""


class Forbidden(Exception):
    """A known token whose role may not call this endpoint (403)."""

    def __init__(self, role: str, allowed: tuple[str, ...]) -> None:
        super().__init__(f"role {role} may not do this; allowed: {', '.join(allowed)}")


def require(*roles: str) -> Callable[..., Principal]:
    """A dependency admitting only ``roles``; the roles are listed in the endpoint's docs."""

    def check(request: Request, cred: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]) -> Principal:
        config: GatewayConfig = request.app.state.config
        if cred is None or cred.scheme.lower() != "bearer":
            raise Unauthorized()
        principal = config.lookup(cred.credentials)
        if principal is None:
            raise Unauthorized()
        if principal.role not in roles:
            raise Forbidden(principal.role, roles)
        return principal

    check.roles = roles  # type: ignore[attr-defined]
    return check


def roles_doc(roles: tuple[str, ...]) -> str:
    return "Roles: " + ", ".join(roles) + "."


AnyRole = Annotated[Principal, Depends(require(*ANY_ROLE))]
Manager = Annotated[Principal, Depends(require(*MANAGERS))]
Operator = Annotated[Principal, Depends(require(*OPERATORS))]
Answerer = Annotated[Principal, Depends(require(*ANSWERERS))]
