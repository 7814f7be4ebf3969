"""Security headers: the terminal's content security policy, nosniff and no referrer everywhere."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from services.gateway.app import create_app
from services.gateway.config import development_config
from services.gateway.headers import POLICY


@pytest.fixture(scope="module")
def client() -> TestClient:
    return TestClient(create_app(development_config(), lambda: None))  # type: ignore[arg-type,return-value]


@pytest.mark.parametrize(
    "path", ["/ui/", "/ui/app.js", "/ui/sessions/s-1", "/health", "/specs", "/nowhere", "/docs", "/docs/assets/x.js"]
)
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


def test_the_api_docs_are_served_from_the_gateway_with_no_inline_script(client: TestClient) -> None:
    """FastAPI's own page loaded Swagger UI from a CDN (blank on a site without internet access) and
    ran an inline script, so it had to go without the policy."""
    r = client.get("/docs")
    assert r.status_code == 200 and r.headers["content-security-policy"] == POLICY
    scripts = re.findall(r"<script([^>]*)>(.*?)</script>", r.text, flags=re.S)
    assert scripts and all('src="/' in attrs and body == "" for attrs, body in scripts), scripts
    for ref in re.findall(r'(?:src|href)="([^"]+)"', r.text):
        assert ref.startswith("/"), ref  # nothing from another origin
        assert client.get(ref).status_code == 200, ref
    missing = client.get("/docs/assets/none.js")
    assert missing.status_code == 404 and missing.json()["error"]["code"] == "not_found"
    assert client.get("/redoc", follow_redirects=False).headers["location"] == "/docs"


def test_the_terminal_s_page_has_no_inline_script_or_style(client: TestClient) -> None:
    page = client.get("/ui/").text
    assert "<script>" not in page and "<style" not in page and " style=" not in page
