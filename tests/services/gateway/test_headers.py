"""Security headers: the terminal's content security policy, nosniff and no referrer everywhere."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from services.gateway.app import create_app
from services.gateway.config import development_config
from services.gateway.headers import POLICY


@pytest.fixture(scope="module")
def client() -> TestClient:
    return TestClient(create_app(development_config(), lambda: None))  # type: ignore[arg-type,return-value]


@pytest.mark.parametrize("path", ["/ui/", "/ui/app.js", "/ui/sessions/s-1", "/health", "/specs", "/nowhere"])
def test_every_response_carries_the_policy_and_says_nosniff(client: TestClient, path: str) -> None:
    r = client.get(path, follow_redirects=False)
    assert r.headers["content-security-policy"] == POLICY, (path, r.status_code)
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["referrer-policy"] == "no-referrer"
    assert r.headers["x-frame-options"] == "DENY"


def test_the_policy_lets_only_the_gateway_s_own_scripts_run() -> None:
    directives = dict(d.split(" ", 1) for d in POLICY.split("; "))
    assert directives["script-src"] == "'self'" and "unsafe" not in POLICY
    assert directives["frame-ancestors"] == "'none'"


def test_fastapi_s_docs_page_keeps_working_without_the_policy(client: TestClient) -> None:
    r = client.get("/docs")
    assert r.status_code == 200 and "content-security-policy" not in r.headers
    assert r.headers["x-content-type-options"] == "nosniff"


def test_the_terminal_s_page_has_no_inline_script_or_style(client: TestClient) -> None:
    page = client.get("/ui/").text
    assert "<script>" not in page and "<style" not in page and " style=" not in page
