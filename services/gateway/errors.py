"""The one error format of the HTTP API: ``{"error": {"code", "message", "field"}}``.

Invalid input 422, too large 413, unknown ids 404, conflicts 409, no or unknown token 401, a
role not allowed 403, 503 with ``Retry-After`` when the bus or a service does not answer.
Every text is made safe to encode (a lone surrogate of the input is shown escaped).
"""

from __future__ import annotations

from fastapi.responses import JSONResponse

from shared.errors import PrefleetError, Unavailable

STATUS = {
    "invalid_input": 422,
    "format_error": 422,
    "planning_error": 422,
    "too_large": 413,
    "not_found": 404,
    "already_exists": 409,
    "conflict": 409,
    "forbidden": 403,
    "unavailable": 503,
    "cancelled": 503,  # a style job's worker saw its caller gone (a bus outage dropped the token): ask again
}


def _safe(text: str | None) -> str | None:
    return None if text is None else text.encode("utf-8", "backslashreplace").decode("utf-8")


def error(
    status: int, code: str, message: str, field: str | None = None, headers: dict[str, str] | None = None
) -> JSONResponse:
    body = {"error": {"code": code, "message": _safe(message), "field": _safe(field)}}
    return JSONResponse(body, status, headers=headers)


def response_of(exc: PrefleetError) -> JSONResponse:
    """The response of one of prefleet's errors (an unexpected one says only that it failed)."""
    headers = None
    if isinstance(exc, Unavailable):
        headers = {"Retry-After": str(max(1, round(exc.retry_after_s or 1)))}
    status = STATUS.get(exc.code, 500)
    message = exc.message if status != 500 else "the service failed; its log says why"
    return error(status, exc.code, message, getattr(exc, "field", None), headers)


def unauthorized() -> JSONResponse:
    return error(
        401, "unauthorized", "a valid bearer token is required", "Authorization", {"WWW-Authenticate": "Bearer"}
    )
