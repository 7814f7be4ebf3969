"""The API's error responses in ``/openapi.json``: every status an operation can answer, one body.

FastAPI documents only a 422 with its own ``{"detail": [...]}`` body, which the gateway never
sends. Every error the gateway sends is ``{"error": {"code", "message", "field"}}``
(:mod:`services.gateway.errors`); this module documents it for the statuses each operation can
give, from what the operation has:

- a token (its ``security``): 401 for no or an unknown token, 403 for a role not allowed;
- parameters or a body: 422 for invalid input, 404 for an id the fleet does not know;
- a body: 413 for one above the limits (:mod:`services.gateway.guard`);
- a write (``POST``, ``PUT``): 409 for a stale base version or a name already taken;
- anything but the liveness and metrics routes: 503 with ``Retry-After`` while the bus or a
  service does not answer.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from pydantic import BaseModel, Field

ERROR_SCHEMA = "Error"
LOCAL = frozenset({"/health", "/metrics"})  # answered by the gateway alone
WRITES = frozenset({"post", "put", "patch", "delete"})
WHY = {
    "401": "No token, or one the gateway does not know (`WWW-Authenticate: Bearer`).",
    "403": "The token's role may not take this action; the message names the roles that may.",
    "404": "An id (spec, version, map, session, robot type, job) the fleet does not know.",
    "409": "A conflict: a base version that is no longer the latest, a name already taken, a closed session.",
    "413": "A body, upload or recording above the gateway's limits; the message names the limit.",
    "422": "Invalid input: `field` names it and the message says what was expected.",
    "503": "The bus or a service did not answer in time; retry after `Retry-After` seconds.",
}


class ErrorDetail(BaseModel):
    code: str = Field(description="machine-readable reason, e.g. invalid_input, not_found, conflict")
    message: str = Field(description="one plain sentence for a person")
    field: str | None = Field(description="the input at fault (a dotted path), if one is")


class ErrorBody(BaseModel):
    """The body of every error response."""

    error: ErrorDetail


def statuses(path: str, method: str, operation: dict[str, Any]) -> list[str]:
    """The error statuses ``method path`` can answer (see the module's rules)."""
    codes: set[str] = set()
    if operation.get("security"):
        codes |= {"401", "403"}
    if operation.get("parameters") or "requestBody" in operation:
        codes |= {"404", "422"}
    if "requestBody" in operation:
        codes.add("413")
    if method in WRITES:
        codes.add("409")
    if path not in LOCAL:
        codes.add("503")
    return sorted(codes)


def document_errors(app: FastAPI) -> None:
    """Make ``app.openapi()`` document :class:`ErrorBody` for every error status of every operation."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        body = ErrorBody.model_json_schema(ref_template="#/components/schemas/{model}")
        components.update(body.pop("$defs", {}))
        components[ERROR_SCHEMA] = body
        ref = {"$ref": f"#/components/schemas/{ERROR_SCHEMA}"}
        for path, operations in schema.get("paths", {}).items():
            for method, operation in operations.items():
                responses = operation.setdefault("responses", {})
                for code in statuses(path, method, operation):
                    if code in responses and "HTTPValidationError" not in str(responses[code]):
                        continue  # the route documents it itself (e.g. /ready's 503)
                    responses[code] = {"description": WHY[code], "content": {"application/json": {"schema": ref}}}
        for unused in ("HTTPValidationError", "ValidationError"):
            components.pop(unused, None)
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
