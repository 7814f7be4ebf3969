"""The HTTP API (FastAPI, OpenAPI at ``/openapi.json``): errors translated at this edge only.

Every error is ``{"error": {"code", "message", "field"}}`` (:mod:`services.gateway.errors`),
the message one plain sentence, the framework's own 400/404/405 and failures included. The
token, the body's size and the JSON body's form are checked before any route
(:mod:`services.gateway.guard`).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Any

import anyio.to_thread
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest
from prometheus_client.metrics_core import Metric
from pydantic import ValidationError
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from services.gateway import (
    docs,
    routes_feedback,
    routes_imports,
    routes_lifecycle,
    routes_sessions,
    routes_specs,
    routes_styles,
    routes_ui,
)
from services.gateway.auth import Unauthorized
from services.gateway.bus import GatewayBus
from services.gateway.config import GatewayConfig
from services.gateway.errors import STATUS, error, response_of, unauthorized
from services.gateway.guard import Guard, flat
from services.gateway.headers import SecurityHeaders
from services.gateway.jobs import StyleJobs
from services.gateway.models import Health, Ready
from services.gateway.openapi import document_errors
from services.metrics import RequestMetrics
from shared.contracts.base import from_error, invalid_input
from shared.errors import InvalidInput, PrefleetError, Unavailable
from shared.limits import DEFAULT_LIMITS, Limits

log = logging.getLogger(__name__)
THREADS = 200  # worker threads for the routes
HTTP_CODES = {400: "bad_request", 404: "not_found", 405: "method_not_allowed", 413: "too_large"}


def _request_error(exc: RequestValidationError) -> InvalidInput:
    """The first problem of a request, its field named without FastAPI's ``body``/``query`` prefix."""
    first: dict[str, Any] = dict(exc.errors()[0]) if exc.errors() else {}
    if first.get("type") == "json_invalid":
        return InvalidInput("body", "a valid JSON document", (first.get("ctx") or {}).get("error"))
    loc = first.get("loc", ())
    if loc and loc[0] in ("body", "query", "path", "form", "header"):
        first["loc"] = loc[1:] or (loc[0],)
    return from_error(first)


def allowed_methods(app: FastAPI, path: str) -> list[str]:
    """Every method some route of ``app`` serves at ``path`` (the ``Allow`` header of a 405)."""
    methods: set[str] = set()
    for route in flat(app.router.routes):
        if getattr(route, "methods", None):
            regex = getattr(route, "path_regex", None)
            if regex is not None and regex.match(path):
                methods |= set(route.methods)  # type: ignore[attr-defined]
    return sorted(methods)


class BusMetrics:
    """The metrics the gateway's bus keeps (robot status reports dropped), once the bus exists."""

    def __init__(self, app: FastAPI) -> None:
        self.app = app

    def collect(self) -> list[Metric]:
        statuses = getattr(getattr(self.app.state, "bus", None), "statuses", None)
        return list(statuses.collect()) if statuses is not None else []


def create_app(config: GatewayConfig, make_bus: Callable[[], GatewayBus], limits: Limits = DEFAULT_LIMITS) -> FastAPI:
    registry = CollectorRegistry()
    metrics = RequestMetrics("gateway", registry)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Routes are plain functions run on worker threads that mostly wait for the bus; with the
        # default 40 threads, 40 operators waiting for their answers would hold up every read.
        anyio.to_thread.current_default_thread_limiter().total_tokens = THREADS
        app.state.bus = make_bus()
        app.state.style_jobs = StyleJobs(limits.style_jobs)
        try:
            yield
        finally:
            app.state.style_jobs.close()
            app.state.bus.close()

    app = FastAPI(
        title="prefleet gateway",
        version="1",
        lifespan=lifespan,
        description="Maps, traffic-rule specifications, robot tasks and learning sessions.",
        docs_url=None,  # served by services/gateway/docs.py, from the gateway's own copies
        redoc_url=None,
    )
    app.state.config = config
    app.state.limits = limits
    registry.register(BusMetrics(app))

    @app.exception_handler(PrefleetError)
    async def prefleet_error(request: Request, exc: PrefleetError) -> JSONResponse:
        # the caller's own mistakes are its to read; a service that did not answer or failed is the operators'
        watch = getattr(getattr(request.app.state, "bus", None), "watch", None)  # None: a bus without one
        if isinstance(exc, Unavailable) and watch is not None and not watch.connected:
            # no service answers because the gateway has no router: say that, not which service
            where = ", ".join(request.app.state.bus.cfg.connect)
            exc = Unavailable(f"the bus router ({where})", retry_after_s=exc.retry_after_s or 1.0)
        if isinstance(exc, Unavailable) or exc.code not in STATUS:
            log.warning("%s %s answered %s: %s", request.method, request.url.path, exc.code, exc.message)
        return response_of(exc)

    @app.exception_handler(Unauthorized)
    async def no_token(request: Request, exc: Unauthorized) -> JSONResponse:
        return unauthorized()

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
        code = HTTP_CODES.get(exc.status_code, "http_error")
        headers = getattr(exc, "headers", None)
        if exc.status_code == 405:  # Starlette's Allow names the first matching route's methods only
            headers = {**(headers or {}), "Allow": ", ".join(allowed_methods(request.app, request.url.path))}
        return error(exc.status_code, code, str(exc.detail), None, headers)

    @app.exception_handler(Exception)
    async def internal(request: Request, exc: Exception) -> JSONResponse:
        log.exception("%s %s failed", request.method, request.url.path)
        return error(500, "internal", "the gateway failed; its log says why")

    # /health, /ready and /metrics run on the event loop: they answer while every worker thread waits for the bus
    @app.get("/health", tags=["health"], summary="Liveness of the gateway process. No token needed.")
    async def health() -> Health:
        return Health()

    @app.get(
        "/ready",
        tags=["health"],
        summary="Readiness: the services the gateway needs answer. No token needed.",
        response_model=Ready,
        responses={503: {"model": Ready}},
    )
    async def ready(request: Request) -> JSONResponse:
        state = request.app.state.bus.ready()  # local and immediate (liveliness tokens seen)
        ok = all(state.values())
        body = Ready(ready=ok, services=state).model_dump()
        return JSONResponse(body, 200 if ok else 503, headers=None if ok else {"Retry-After": "2"})

    @app.get("/metrics", tags=["health"], summary="Prometheus metrics. No token needed.", response_class=Response)
    async def prometheus() -> Response:
        metrics.set_queue_depth(anyio.to_thread.current_default_thread_limiter().statistics().tasks_waiting)
        return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)

    app.include_router(docs.router)
    app.mount(docs.ASSETS, docs.assets(), name="docs-assets")
    app.include_router(routes_ui.router)
    app.mount("/ui", StaticFiles(directory=routes_ui.STATIC_DIR, html=True), name="ui")
    app.include_router(routes_specs.router)
    app.include_router(routes_imports.router)
    app.include_router(routes_sessions.router)
    app.include_router(routes_lifecycle.router)
    app.include_router(routes_styles.router)
    app.include_router(routes_feedback.router)
    document_errors(app)
    app.add_middleware(Guard, config=lambda: app.state.config, limits=limits, routes=lambda: app.router.routes)
    app.add_middleware(Observe, metrics=metrics)
    app.add_middleware(SecurityHeaders)
    return app


class Observe:
    """Every request's seconds and status by route template (plain ASGI: no response is wrapped)."""

    def __init__(self, app: ASGIApp, *, metrics: RequestMetrics) -> None:
        self.app, self.metrics = app, metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        status = 500  # if the application fails before it answers
        answered = False
        stream_opened: float | None = None  # an event stream is served once it is open, not when it closes

        async def sent(message: Message) -> None:
            nonlocal status, stream_opened, answered
            if message["type"] == "http.response.start":
                status, answered = int(message["status"]), True
                types = [v for k, v in message.get("headers", ()) if k.lower() == b"content-type"]
                if any(v.startswith(b"text/event-stream") for v in types):
                    stream_opened = time.perf_counter()
            await send(message)

        try:
            await self.app(scope, receive, sent)
        except asyncio.CancelledError:  # the server stopping gave up on the request: say so, not 500
            if not answered:
                status = 503
                stopping = "the gateway is stopping; retry once it is back"
                await error(503, "unavailable", stopping, None, {"Retry-After": "2"})(scope, receive, send)
            raise
        finally:
            op = f"{scope.get('method', '')} {getattr(scope.get('route'), 'path', 'unmatched')}"
            self.metrics.observe(op, str(status), (stream_opened or time.perf_counter()) - started)
