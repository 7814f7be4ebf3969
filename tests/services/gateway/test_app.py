"""The gateway stopping: requests it gives up on are answered 503, not 500, and style waits end first."""

from __future__ import annotations

import asyncio
import contextlib
import json
from typing import Any

import uvicorn
from prometheus_client import CollectorRegistry

from services.gateway.app import Observe
from services.gateway.main import Server
from services.metrics import RequestMetrics


def test_a_request_cancelled_by_the_server_stopping_is_answered_503() -> None:
    async def waiting(scope: Any, receive: Any, send: Any) -> None:
        raise asyncio.CancelledError("Task cancelled, timeout graceful shutdown exceeded")

    sent: list[dict[str, Any]] = []

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    async def receive() -> dict[str, Any]:
        return {"type": "http.request", "body": b"", "more_body": False}

    app = Observe(waiting, metrics=RequestMetrics("gateway", CollectorRegistry()))
    scope = {"type": "http", "method": "GET", "path": "/style-jobs/x", "headers": []}
    with contextlib.suppress(asyncio.CancelledError):  # the cancellation goes on to the server
        asyncio.run(app(scope, receive, send))
    start, body = sent
    assert start["status"] == 503 and (b"retry-after", b"2") in start["headers"]
    assert json.loads(body["body"])["error"]["code"] == "unavailable"


def test_the_server_ends_the_style_waits_before_it_stops() -> None:
    calls: list[str] = []

    async def app(scope: Any, receive: Any, send: Any) -> None:
        raise AssertionError("no request")

    server = Server(lambda: calls.append("stopping"), lambda: None, uvicorn.Config(app, timeout_graceful_shutdown=0))
    server.servers, server.force_exit = [], True  # nothing was started: no sockets, no lifespan to end
    asyncio.run(server.shutdown())
    assert calls == ["stopping"]
