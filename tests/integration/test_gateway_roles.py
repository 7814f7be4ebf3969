"""Who may call what on the gateway: every endpoint against every role and bad tokens, on a real
uvicorn process, the production mode's refusal of development or short tokens, and what a reading
role's waits may not take from the others."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

from services.gateway.app import THREADS
from services.gateway.config import DEVELOPMENT_TOKENS
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg
from tests.integration.conftest import Fleet, wait_for
from tests.integration.test_gateway import ok
from tests.style_example import FLOOR, demonstration_csvs

ALL = {"admin", "fleet-manager", "operator", "viewer"}
# (method, path, roles allowed). Bodies are empty: allowed roles get past auth to a 4xx about the body or id.
ENDPOINTS = [
    ("POST", "/maps/generate", {"admin", "fleet-manager"}),
    ("GET", "/maps/0000", {"admin", "fleet-manager", "operator", "viewer"}),
    ("POST", "/specs", {"admin", "fleet-manager"}),
    ("GET", "/specs", {"admin", "fleet-manager", "operator", "viewer"}),
    ("GET", "/specs/nope", {"admin", "fleet-manager", "operator", "viewer"}),
    ("GET", "/specs/nope/versions", {"admin", "fleet-manager", "operator", "viewer"}),
    ("GET", "/specs/nope/versions/1", {"admin", "fleet-manager", "operator", "viewer"}),
    ("POST", "/specs/nope/versions", {"admin", "fleet-manager"}),
    ("GET", "/specs/nope/diff?a=1&b=2", {"admin", "fleet-manager", "operator", "viewer"}),
    ("POST", "/specs/nope/revert", {"admin", "fleet-manager"}),
    ("PUT", "/fleet/assignments", {"admin", "fleet-manager"}),
    ("GET", "/fleet/assignments", {"admin", "fleet-manager", "operator", "viewer"}),
    ("POST", "/plan", {"admin", "fleet-manager", "operator"}),
    ("POST", "/sessions", {"admin", "fleet-manager", "operator"}),
    ("GET", "/sessions/nope", {"admin", "fleet-manager", "operator", "viewer"}),
    ("GET", "/sessions/nope/query", {"admin", "fleet-manager", "operator"}),
    ("POST", "/sessions/nope/answers", {"admin", "operator"}),
    ("GET", "/sessions/nope/revised-spec", {"admin", "fleet-manager", "operator", "viewer"}),
    ("POST", "/sessions/nope/accept", {"admin", "fleet-manager"}),
    ("POST", "/sessions/nope/close", {"admin", "fleet-manager", "operator"}),
    ("GET", "/sessions", ALL),
    ("GET", "/sessions/nope/report", ALL),
    ("GET", "/whoami", ALL),
    ("GET", "/fleet/robots", ALL),
    ("GET", "/strategies", ALL),
    ("GET", "/specs/nope/versions/1/constraints", ALL),
    ("POST", "/imports/nav2", {"admin", "fleet-manager"}),
    ("POST", "/maps", {"admin", "fleet-manager"}),
    ("GET", "/events", ALL),
    ("GET", "/sessions/nope/accept-preview", ALL),
    ("PUT", "/maps/nope/points-of-interest", {"admin", "fleet-manager"}),
    ("PUT", "/robot-types/nope/style", {"admin", "fleet-manager"}),
    ("POST", "/robot-types/nope/style/demonstrations", {"admin", "fleet-manager"}),
    ("GET", "/robot-types", ALL),
    ("GET", "/robot-types/nope/style", ALL),
    ("GET", "/robot-types/nope/style/control-set", ALL),
    ("GET", "/style-jobs", ALL),
    ("GET", "/style-jobs/nope", ALL),
    ("POST", "/plan/compare", {"admin", "fleet-manager", "operator"}),
    ("POST", "/sessions/nope/corrections/preview", {"admin", "fleet-manager", "operator"}),
    ("POST", "/sessions/nope/modifications", {"admin", "fleet-manager", "operator"}),
    ("POST", "/sessions/nope/proposals/1", {"admin", "fleet-manager"}),
]
PUBLIC = {("GET", "/health"), ("GET", "/ready"), ("GET", "/metrics")}


def test_every_role_endpoint_pair_and_bad_tokens(fleet: Fleet) -> None:
    fleet.spec_store()
    url = fleet.gateway(["--timeout", "2"])
    c = httpx.Client(base_url=url, timeout=60)
    for method, path, allowed in ENDPOINTS:
        body = None if method == "GET" else {}
        for bad in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": "Basic YTpi"}):
            r = c.request(method, path, content=b"{not json" if body is not None else None, headers=bad)
            assert r.status_code == 401 and r.json()["error"]["code"] == "unauthorized", (path, bad)
        for role, token in DEVELOPMENT_TOKENS.items():
            if path == "/events" and role in allowed:  # a stream: its status, then hang up
                with c.stream("GET", path, headers={"Authorization": f"Bearer {token}"}) as r:
                    assert r.status_code == 200
                continue
            r = c.request(method, path, json=body, headers={"Authorization": f"Bearer {token}"})
            if role in allowed:
                assert r.status_code not in (401, 403), (role, method, path, r.text)
                assert r.status_code < 500 or r.status_code == 503, (role, method, path, r.text)
            else:
                assert r.status_code == 403, (role, method, path, r.status_code)
                assert r.json()["error"]["code"] == "forbidden"
    schema = ok(c.get("/openapi.json"))
    listed = {(m, p.split("?")[0]) for m, p, _ in ENDPOINTS}
    for template, item in schema["paths"].items():
        for method in item:
            if (method.upper(), template) not in PUBLIC:  # every endpoint of the API is in the matrix
                assert any(m == method.upper() and _matches(template, p) for m, p in listed), (method, template)
    for method, path, allowed in ENDPOINTS:
        template = next(p for p in schema["paths"] if _matches(p, path.split("?")[0]))
        doc = schema["paths"][template][method.lower()]["description"]
        roles = ", ".join(r for r in ("admin", "fleet-manager", "operator", "viewer") if r in allowed)
        assert doc.startswith(f"Roles: {roles} ("), (path, doc)
        replies = schema["paths"][template][method.lower()]["responses"]
        ok_reply = next(v for k, v in replies.items() if k.startswith("2"))
        if path != "/events":  # a stream of events, described in words
            assert ok_reply["content"]["application/json"]["schema"], path  # every reply has a schema
    for public in ("/health", "/metrics", "/openapi.json"):
        assert c.get(public).status_code == 200


def _matches(template: str, path: str) -> bool:
    a, b = template.strip("/").split("/"), path.strip("/").split("/")
    return len(a) == len(b) and all(x == y or x.startswith("{") for x, y in zip(a, b, strict=True))


def test_production_mode_refuses_development_or_short_tokens(tmp_path: Path) -> None:
    for token, expected in ((DEVELOPMENT_TOKENS["admin"], "not a development token"), ("short", "at least 24")):
        cfg = tmp_path / "tokens.json"
        cfg.write_text(json.dumps({"mode": "production", "tokens": [{"name": "a", "role": "admin", "token": token}]}))
        run = subprocess.run(
            [sys.executable, "-m", "services.cli", "gateway", "--config", str(cfg), "--port", "1"],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert run.returncode == 2 and expected in run.stderr
    (tmp_path / "empty.json").write_text(json.dumps({"mode": "production", "tokens": []}))
    run = subprocess.run(
        [sys.executable, "-m", "services.cli", "gateway", "--config", str(tmp_path / "empty.json")],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert run.returncode == 2 and "at least one token" in run.stderr


def test_a_viewers_waits_on_a_style_job_leave_every_route_answering(fleet: Fleet) -> None:
    """``GET /style-jobs/{id}?wait_s=`` is every role's; more waits than the gateway has worker
    threads must not stall the routes that run on them (before: each wait held a thread, and an
    operator's ``GET /specs`` answered only once the viewer's waits ended)."""
    fleet.spec_store()
    url = fleet.gateway()
    h = fleet.call()(ops.MAP_PUT, st.MapPut(map=GridMsg.of(FLOOR))).map_hash
    files = [
        ("demonstrations", (f"d{i}.csv", text.encode(), "text/csv")) for i, text in enumerate(demonstration_csvs())
    ]
    manager = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['fleet-manager']}"}
    job = ok(
        httpx.post(
            f"{url}/robot-types/tugger/style/demonstrations?background=true",
            headers=manager,
            files=files,
            data={"map_hash": h, "k": "8", "samples": "2"},
            timeout=60,
        ),
        202,
    )["job_id"]
    started = ok(httpx.get(f"{url}/style-jobs/{job}?wait_s=30&status=queued", headers=manager, timeout=60))
    assert started["status"] == "running"  # no planner worker: it waits for one for a minute
    port = int(url.rsplit(":", 1)[1])
    wait = (
        f"GET /style-jobs/{job}?wait_s=30 HTTP/1.1\r\nHost: 127.0.0.1\r\n"
        f"Authorization: Bearer {DEVELOPMENT_TOKENS['viewer']}\r\n\r\n"
    ).encode()

    async def attack() -> float:
        streams = []
        try:
            for _ in range(THREADS + 20):
                reader, writer = await asyncio.open_connection("127.0.0.1", port)
                writer.write(wait)
                await writer.drain()
                streams.append((reader, writer))
            async with httpx.AsyncClient(base_url=url, timeout=60) as c:
                t0 = time.monotonic()
                r = await c.get("/specs", headers={"Authorization": f"Bearer {DEVELOPMENT_TOKENS['operator']}"})
                took = time.monotonic() - t0
            assert r.status_code == 200, r.text
            return took
        finally:
            for _, writer in streams:
                writer.close()

    took = asyncio.run(attack())
    assert took < 10, f"GET /specs took {took:.1f} s behind {THREADS + 20} waits"  # before: about 30 s
    assert ok(httpx.get(f"{url}/style-jobs/{job}", headers=manager))["status"] == "running"  # the waits were open


def test_sighup_reloads_the_token_file_and_ends_the_streams_of_tokens_taken_away(fleet: Fleet) -> None:
    """Tokens could change only with a restart of the gateway, which dropped every operator's
    requests and streams; and a stream stayed open on the token it was opened with."""
    ann, bob, cid = (f"{name}-{'x' * 30}" for name in ("ann", "bob", "cid"))
    path = fleet.tmp / "tokens.json"

    def write(tokens: list[tuple[str, str, str]], mode: int = 0o600) -> None:
        doc = {"mode": "production", "tokens": [{"name": n, "role": r, "token": t} for n, r, t in tokens]}
        path.write_text(json.dumps(doc))
        path.chmod(mode)

    def role(token: str) -> str | int:
        r = httpx.get(f"{url}/whoami", headers={"Authorization": f"Bearer {token}"}, timeout=10)
        return str(r.json()["role"]) if r.status_code == 200 else r.status_code

    write([("ann", "admin", ann), ("bob", "operator", bob)])
    url = fleet.gateway(["--config", str(path)])
    proc = fleet.gateways[int(url.rsplit(":", 1)[1])]
    assert proc.log_path is not None

    def reload(expect: str) -> None:
        seen = proc.log_path.read_text().count(expect)  # type: ignore[union-attr]
        os.kill(proc.popen.pid, signal.SIGHUP)
        wait_for(lambda: proc.log_path.read_text().count(expect) > seen, 30, expect)  # type: ignore[union-attr]

    headers = {"Authorization": f"Bearer {bob}", "Accept": "text/event-stream"}
    with httpx.stream("GET", f"{url}/events", headers=headers, timeout=30) as stream:
        lines = stream.iter_lines()
        assert next(lines) == "event: hello"
        write([("bob", "viewer", bob), ("cid", "operator", cid)])
        reload("token file reloaded: 2 tokens; added cid (operator), removed ann, bob is now viewer")
        rest = [line for line in lines if line.startswith("event:")]  # the stream ends after it
    assert rest[-1] == "event: revoked", rest
    assert (role(ann), role(bob), role(cid)) == (401, "viewer", "operator")
    # a file the gateway would refuse at start is refused on reload too, and the tokens in force stay
    for bad, mode, why in (
        ("{not json", 0o600, "valid JSON"),
        (
            json.dumps({"mode": "production", "tokens": [{"name": "d", "role": "admin", "token": "x" * 30}]}),
            0o644,
            "only its owner may read",
        ),
        (json.dumps({"tokens": [{"name": "d", "role": "admin", "token": "short"}]}), 0o600, "restart the gateway"),
    ):
        path.write_text(bad)
        path.chmod(mode)
        reload("token file not reloaded, the old tokens stay")
        assert why in proc.log_path.read_text().splitlines()[-1]
        assert (role(ann), role(bob), role(cid)) == (401, "viewer", "operator")
