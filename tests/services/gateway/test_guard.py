"""The gateway's guard and error format, in-process (no bus: a stub answers nothing)."""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable, Iterator
from types import SimpleNamespace
from typing import Any

import pytest
from fastapi.testclient import TestClient
from prometheus_client import CollectorRegistry

from services.gateway import app as gateway_app
from services.gateway.app import create_app
from services.gateway.config import DEVELOPMENT_TOKENS, development_config
from services.metrics import RequestMetrics
from shared.errors import NotFound, Unavailable
from shared.limits import Limits

MANAGER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['fleet-manager']}"}
VIEWER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['viewer']}"}
LIMITS = Limits(json_bytes=4096, body_bytes=8192, json_depth=8, string_chars=100)


class NoBus:
    """Every bus call is answered 'not found'; records how many were made."""

    def __init__(self) -> None:
        self.calls = 0

    def call(self, *args: Any, **kwargs: Any) -> Any:
        self.calls += 1
        raise NotFound("spec", "x")

    def version(self, *args: Any, **kwargs: Any) -> Any:
        return self.call()

    def close(self) -> None:
        pass


@pytest.fixture
def client() -> Iterator[tuple[TestClient, NoBus]]:
    bus = NoBus()
    app = create_app(development_config(), lambda: bus, LIMITS)  # type: ignore[arg-type,return-value]
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c, bus


def error_of(r: Any, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error"} and set(body["error"]) == {"code", "message", "field"}, body
    return dict(body["error"])


def test_no_token_is_401_before_the_body_is_read(client: tuple[TestClient, NoBus]) -> None:
    c, bus = client
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": "Basic abc"}):
        r = c.post("/specs", content=b"{not json", headers={**headers, "content-type": "application/json"})
        assert error_of(r, 401)["code"] == "unauthorized"
        r = c.post("/specs", content=b"x" * 100_000, headers=headers)
        assert error_of(r, 401)["code"] == "unauthorized"  # not 413: the body is never read
    viewer = c.post("/specs", content=b"{not json", headers={**VIEWER, "content-type": "application/json"})
    assert error_of(viewer, 403)["code"] == "forbidden"
    assert bus.calls == 0


@pytest.mark.parametrize(
    ("body", "status", "field"),
    [
        (b"{not json", 422, "body"),
        (b'{"spec_id": NaN}', 422, "body"),
        (b'{"spec_id": 1e400}', 422, "spec_id"),
        (b'{"spec_id": 123456789012345678901234567890}', 422, "spec_id"),
        (b'{"spec_id": "\\ud800"}', 422, "spec_id"),
        (b'{"\\udfff": 1}', 422, "body key"),
        (json.dumps({"spec_id": "x" * 101}).encode(), 413, "spec_id"),
        (b"[" * 9 + b"]" * 9, 422, "[0]" * 8),
        (b"[" * 100_000, 413, "body"),
        (b"[" * 3000 + b"]" * 3000, 413, "body"),
    ],
)
def test_json_bodies_are_refused_in_the_error_format(
    client: tuple[TestClient, NoBus], body: bytes, status: int, field: str
) -> None:
    c, bus = client
    r = c.post("/specs", content=body, headers={**MANAGER, "content-type": "application/json"})
    assert error_of(r, status)["field"] == field
    assert bus.calls == 0


def test_a_deep_document_within_the_size_is_refused_without_recursion(client: tuple[TestClient, NoBus]) -> None:
    c, _ = client
    r = c.post("/specs", content=b"[" * 2000 + b"]" * 2000, headers={**MANAGER, "content-type": "application/json"})
    assert error_of(r, 422)["field"] == "body"


def test_uploads_are_counted_while_they_stream(client: tuple[TestClient, NoBus]) -> None:
    c, bus = client

    def chunks() -> Iterator[bytes]:
        for _ in range(20):
            yield b"y" * 1000

    r = c.post("/maps", content=chunks(), headers={**MANAGER, "content-type": "multipart/form-data; boundary=b"})
    streamed = error_of(r, 413)
    assert streamed["code"] == "too_large"
    assert streamed["message"] == "body: expected a request body of at most 8,192 bytes, got more than 8,192 bytes"
    r = c.post("/maps", files=[("files", ("a.map", b"z" * 9000))], headers=MANAGER)
    said = error_of(r, 413)
    assert said["code"] == "too_large" and said["message"].startswith("body: expected a request body of at most 8,192")
    assert said["message"].endswith(f", got {int(r.request.headers['content-length']):,} bytes")  # both with commas
    assert bus.calls == 0


def test_framework_errors_use_the_error_format(client: tuple[TestClient, NoBus]) -> None:
    c, _ = client
    assert error_of(c.get("/no/such/path"), 404)["code"] == "not_found"
    assert error_of(c.delete("/specs", headers=MANAGER), 405)["code"] == "method_not_allowed"
    assert error_of(c.get("/specs/x/versions/notanumber", headers=VIEWER), 422)["field"] == "version"
    assert error_of(c.get("/specs/x", headers=VIEWER), 404)["message"] == "spec 'x' not found"
    assert c.get("/health").status_code == 200  # no token needed


def test_refused_requests_are_counted_under_their_route(client: tuple[TestClient, NoBus]) -> None:
    c, _ = client
    assert error_of(c.post("/specs", json={}), 401)["code"] == "unauthorized"
    assert error_of(c.post("/specs/wh/versions", json={}, headers=VIEWER), 403)["code"] == "forbidden"
    assert error_of(c.post("/specs", content=b"[" * 50, headers=MANAGER), 422)["field"] == "body"
    assert c.get("/openapi.json").status_code == 200
    assert error_of(c.get("/no/such/path"), 404)["code"] == "not_found"
    text = c.get("/metrics").text
    for op, outcome in (
        ("POST /specs", "401"),
        ("POST /specs/{spec_id}/versions", "403"),
        ("POST /specs", "422"),
        ("GET /openapi.json", "200"),
        ("GET unmatched", "404"),
    ):
        assert f'prefleet_requests_total{{op="{op}",outcome="{outcome}",service="gateway"}} 1.0' in text, (op, text)
    assert 'op="POST unmatched"' not in text


class DownBus(NoBus):
    """spec_store does not answer."""

    def call(self, *args: Any, **kwargs: Any) -> Any:
        self.calls += 1
        raise Unavailable("spec_store (spec/get)")


def test_a_service_that_does_not_answer_is_logged_once_and_a_callers_mistake_not_at_all(
    caplog: pytest.LogCaptureFixture,
) -> None:
    for bus in (NoBus(), DownBus()):
        app = create_app(development_config(), lambda b=bus: b, LIMITS)  # type: ignore[misc]
        with TestClient(app, raise_server_exceptions=False) as c, caplog.at_level(logging.INFO):
            caplog.clear()
            r = c.get("/specs/wh", headers=VIEWER)
            c.get("/specs/nope/versions/x", headers=VIEWER)  # a 422 of the caller's
            c.post("/specs", json={}, headers=VIEWER)  # a 403
        problems = [rec for rec in caplog.records if rec.levelno >= logging.WARNING]
        if isinstance(bus, DownBus):
            assert error_of(r, 503)["code"] == "unavailable" and r.headers["Retry-After"] == "1"
            [line] = problems
            assert line.getMessage() == (
                "GET /specs/wh answered unavailable: spec_store (spec/get) is unavailable; retry in 1 s"
            )
        else:
            assert error_of(r, 404)["code"] == "not_found" and problems == []


def within(seconds: float, fn: Callable[[], Any]) -> Any:
    """``fn()``'s result, or a failure when it has not returned within ``seconds``."""
    out: list[Any] = []
    t = threading.Thread(target=lambda: out.append(fn()), daemon=True)
    t.start()
    t.join(seconds)
    assert out, f"no answer within {seconds} s"
    return out[0]


def test_health_ready_and_metrics_answer_while_every_route_thread_waits(monkeypatch: pytest.MonkeyPatch) -> None:
    release = threading.Event()

    class SlowBus(NoBus):
        entered = 0  # requests that reached the bus

        def ready(self) -> dict[str, bool]:
            return {"spec_store": True, "planner": True, "learner": True}

        def call(self, *args: Any, **kwargs: Any) -> Any:
            self.entered += 1
            release.wait(60)
            return super().call()

    monkeypatch.setattr(gateway_app, "THREADS", 1)
    bus = SlowBus()
    app = create_app(development_config(), lambda: bus, LIMITS)  # type: ignore[arg-type,return-value]
    with TestClient(app, raise_server_exceptions=False) as c:
        waiting = [threading.Thread(target=c.get, args=("/specs/wh",), kwargs={"headers": VIEWER}) for _ in range(3)]
        for t in waiting:
            t.start()
        try:
            depth = 'prefleet_queue_depth{service="gateway"}'
            deadline = time.monotonic() + 30
            while f"{depth} 2.0" not in within(5, lambda: c.get("/metrics").text):  # one served, two queued
                assert time.monotonic() < deadline, "the two requests behind the first were never counted"
            assert within(5, lambda: c.get("/health").status_code) == 200
            assert within(5, lambda: c.get("/ready").status_code) == 200
            assert bus.entered == 1
        finally:
            release.set()
            for t in waiting:
                t.join(30)
        assert f"{depth} 0.0" in within(5, lambda: c.get("/metrics").text) and bus.entered == 3


def test_an_event_stream_is_timed_until_it_opens_not_until_it_closes(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [1000.0]
    monkeypatch.setattr(gateway_app.time, "perf_counter", lambda: clock[0])

    async def inner(scope: Any, receive: Any, send: Any) -> None:
        scope["route"] = SimpleNamespace(path=scope["path"])  # as the router would
        kind = b"text/event-stream" if scope["path"] == "/stream" else b"text/plain"
        clock[0] += 0.002  # until the headers
        await send({"type": "http.response.start", "status": 200, "headers": [(b"content-type", kind)]})
        clock[0] += 100.0  # a stream stays open for as long as its client listens
        await send({"type": "http.response.body", "body": b"x"})

    registry = CollectorRegistry()
    metrics = RequestMetrics("gateway", registry)
    c = TestClient(gateway_app.Observe(inner, metrics=metrics))  # no lifespan: the inner app serves http only
    assert c.get("/stream").status_code == 200 and c.get("/slow").status_code == 200
    sums = {
        s.labels["op"]: s.value
        for family in registry.collect()
        for s in family.samples
        if s.name == "prefleet_request_seconds_sum"
    }
    assert sums == {"GET /stream": pytest.approx(0.002), "GET /slow": pytest.approx(100.002)}
