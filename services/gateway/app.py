"""The HTTP API (FastAPI, OpenAPI at ``/openapi.json``): errors translated at this edge only.

Every error is ``{"error": {"code", "message", "field"}}``: invalid input 422, unknown ids
404, conflicts 409, missing or unknown token 401, a role not allowed 403, and 503 with a
``Retry-After`` header when the bus or a service does not answer.
"""

from __future__ import annotations

import time
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest

from services.gateway import routes_sessions, routes_specs, routes_ui
from services.gateway.auth import Forbidden, Unauthorized
from services.gateway.bus import GatewayBus
from services.gateway.config import GatewayConfig
from services.metrics import RequestMetrics
from shared.errors import PrefleetError, Unavailable
from shared.wire import RemoteError

STATUS = {
    "invalid_input": 422,
    "format_error": 422,
    "planning_error": 422,
    "not_found": 404,
    "already_exists": 409,
    "conflict": 409,
    "unavailable": 503,
}


def _error(
    status: int, code: str, message: str, field: str | None = None, headers: dict[str, str] | None = None
) -> JSONResponse:
    return JSONResponse({"error": {"code": code, "message": message, "field": field}}, status, headers=headers)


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
        code = exc.code
        if isinstance(exc, RemoteError):
            code = exc.code if exc.code in STATUS else "internal"
        headers = None
        if isinstance(exc, Unavailable):
            headers = {"Retry-After": str(max(1, round(exc.retry_after_s)))}
        return _error(STATUS.get(code, 500), code, exc.message, getattr(exc, "field", None), headers)

    @app.exception_handler(Unauthorized)
    async def unauthorized(request: Request, exc: Unauthorized) -> JSONResponse:
        return _error(
            401, "unauthorized", "a valid bearer token is required", "Authorization", {"WWW-Authenticate": "Bearer"}
        )

    @app.exception_handler(Forbidden)
    async def forbidden(request: Request, exc: Forbidden) -> JSONResponse:
        return _error(403, "forbidden", str(exc))

    @app.exception_handler(RequestValidationError)
    async def validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        first: dict[str, Any] = exc.errors()[0] if exc.errors() else {}
        field = ".".join(str(p) for p in first.get("loc", ()) if p != "body") or None
        return _error(422, "invalid_input", f"{field}: {first.get('msg', 'invalid request')}", field)

    @app.middleware("http")
    async def observe(request: Request, call_next: Callable[[Request], Any]) -> Response:
        started = time.perf_counter()
        response: Response = await call_next(request)
        route = request.scope.get("route")
        op = f"{request.method} {getattr(route, 'path', 'unmatched')}"
        metrics.observe(op, str(response.status_code), time.perf_counter() - started)
        return response

    @app.get("/health", tags=["health"], summary="Liveness of the gateway process. No token needed.")
    def health() -> dict[str, str]:
        return {"status": "ok"}

    @app.get("/ready", tags=["health"], summary="Readiness: the services the gateway needs answer. No token needed.")
    def ready(request: Request) -> JSONResponse:
        state = request.app.state.bus.ready()
        ok = all(state.values())
        return JSONResponse(
            {"ready": ok, "services": state}, 200 if ok else 503, headers=None if ok else {"Retry-After": "2"}
        )

    @app.get("/metrics", tags=["health"], summary="Prometheus metrics. No token needed.")
    def prometheus() -> Response:
        return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)

    app.include_router(routes_ui.router)
    app.mount("/ui", StaticFiles(directory=routes_ui.STATIC_DIR, html=True), name="ui")
    app.include_router(routes_specs.router)
    app.include_router(routes_sessions.router)
    return app
