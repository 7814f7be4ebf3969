"""The HTTP API (FastAPI, OpenAPI at ``/openapi.json``): errors translated at this edge only.

Every error is ``{"error": {"code", "message", "field"}}``, the message one plain sentence:
invalid input 422, unknown ids 404, conflicts 409, missing or unknown token 401, a role not
allowed 403, 503 with a ``Retry-After`` header when the bus or a service does not answer, and
the framework's own 400/404/405 in the same format.
"""

from __future__ import annotations

import logging
import time
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest
from pydantic import ValidationError
from starlette.exceptions import HTTPException

from services.gateway import routes_feedback, routes_imports, routes_sessions, routes_specs, routes_ui
from services.gateway.auth import Unauthorized
from services.gateway.bus import GatewayBus
from services.gateway.config import GatewayConfig
from services.gateway.models import Health, Ready
from services.metrics import RequestMetrics
from shared.contracts.base import from_error, invalid_input
from shared.errors import InvalidInput, PrefleetError, Unavailable

log = logging.getLogger(__name__)
STATUS = {
    "invalid_input": 422,
    "format_error": 422,
    "planning_error": 422,
    "not_found": 404,
    "already_exists": 409,
    "conflict": 409,
    "forbidden": 403,
    "unavailable": 503,
}


def error(
    status: int, code: str, message: str, field: str | None = None, headers: dict[str, str] | None = None
) -> JSONResponse:
    return JSONResponse({"error": {"code": code, "message": message, "field": field}}, status, headers=headers)


def _request_error(exc: RequestValidationError) -> InvalidInput:
    """The first problem of a request, its field named without FastAPI's ``body``/``query`` prefix."""
    first: dict[str, Any] = dict(exc.errors()[0]) if exc.errors() else {}
    if first.get("type") == "json_invalid":
        return InvalidInput("body", "a valid JSON document", (first.get("ctx") or {}).get("error"))
    loc = first.get("loc", ())
    if loc and loc[0] in ("body", "query", "path", "form", "header"):
        first["loc"] = loc[1:] or (loc[0],)
    return from_error(first)


def create_app(config: GatewayConfig, make_bus: Callable[[], GatewayBus]) -> FastAPI:
    registry = CollectorRegistry()
    metrics = RequestMetrics("gateway", registry)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.bus = make_bus()
        try:
            yield
        finally:
            app.state.bus.close()

    app = FastAPI(
        title="prefleet gateway",
        version="1",
        lifespan=lifespan,
        description="Maps, traffic-rule specifications, robot tasks and learning sessions.",
    )
    app.state.config = config

    @app.exception_handler(PrefleetError)
    async def prefleet_error(request: Request, exc: PrefleetError) -> JSONResponse:
        headers = None
        if isinstance(exc, Unavailable):
            headers = {"Retry-After": str(max(1, round(exc.retry_after_s or 1)))}
        status = STATUS.get(exc.code, 500)
        message = exc.message if status != 500 else "the service failed; its log says why"
        return error(status, exc.code, message, getattr(exc, "field", None), headers)

    @app.exception_handler(Unauthorized)
    async def unauthorized(request: Request, exc: Unauthorized) -> JSONResponse:
        return error(
            401, "unauthorized", "a valid bearer token is required", "Authorization", {"WWW-Authenticate": "Bearer"}
        )

    @app.exception_handler(RequestValidationError)
    async def request_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        err = _request_error(exc)
        return error(422, err.code, err.message, err.field)

    @app.exception_handler(ValidationError)
    async def validation(request: Request, exc: ValidationError) -> JSONResponse:
        err = invalid_input(exc)
        return error(422, err.code, err.message, err.field)

    @app.exception_handler(HTTPException)
    async def http_error(request: Request, exc: HTTPException) -> JSONResponse:
        code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "http_error")
        return error(exc.status_code, code, str(exc.detail), None, getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def internal(request: Request, exc: Exception) -> JSONResponse:
        log.exception("%s %s failed", request.method, request.url.path)
        return error(500, "internal", "the gateway failed; its log says why")

    @app.middleware("http")
    async def observe(request: Request, call_next: Callable[[Request], Any]) -> Response:
        started = time.perf_counter()
        response: Response = await call_next(request)
        route = request.scope.get("route")
        op = f"{request.method} {getattr(route, 'path', 'unmatched')}"
        metrics.observe(op, str(response.status_code), time.perf_counter() - started)
        return response

    @app.get("/health", tags=["health"], summary="Liveness of the gateway process. No token needed.")
    def health() -> Health:
        return Health()

    @app.get(
        "/ready",
        tags=["health"],
        summary="Readiness: the services the gateway needs answer. No token needed.",
        response_model=Ready,
        responses={503: {"model": Ready}},
    )
    def ready(request: Request) -> JSONResponse:
        state = request.app.state.bus.ready()
        ok = all(state.values())
        body = Ready(ready=ok, services=state).model_dump()
        return JSONResponse(body, 200 if ok else 503, headers=None if ok else {"Retry-After": "2"})

    @app.get("/metrics", tags=["health"], summary="Prometheus metrics. No token needed.", response_class=Response)
    def prometheus() -> Response:
        return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)

    app.include_router(routes_ui.router)
    app.mount("/ui", StaticFiles(directory=routes_ui.STATIC_DIR, html=True), name="ui")
    app.include_router(routes_specs.router)
    app.include_router(routes_imports.router)
    app.include_router(routes_sessions.router)
    app.include_router(routes_feedback.router)
    return app
