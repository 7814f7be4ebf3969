"""Every case of the bad-input corpus (``bad_cases/``) against one real fleet, over HTTP and the bus.

Each case must answer its status in the one error format ``{"error": {"code", "message",
"field"}}`` (a bus case: an error reply of its code) and change nothing stored: the test
compares a digest of every table of spec_store's SQLite file, and the learner's sessions,
robots and fleet document, before and after. The gateway and spec_store run with small
limits (``--limit``), so that the size refusals need no large uploads.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from services.bus.rpc import call_raw
from services.gateway.config import DEVELOPMENT_TOKENS
from shared import keys
from shared.contracts.base import pack, unpack
from shared.errors import PrefleetError
from tests.integration.bad_cases import (
    GEO,
    TASK,
    BusCase,
    HttpCase,
    bus_cases,
    field_cases,
    file_cases,
    geojson_cases,
    semantic_cases,
)
from tests.integration.conftest import SITE, Fleet, open_fleet

LIMITS = [
    *("--limit", "file_bytes=400000"),
    *("--limit", "body_bytes=600000"),
    *("--limit", "map_cells=1000000"),
    *("--limit", "assignments=20"),
    *("--limit", "tasks=10"),
    *("--limit", "drive_rows=100"),
]
HTTP = [*field_cases(), *geojson_cases(), *file_cases(), *semantic_cases()]
BUS = bus_cases()
TABLES = ("maps", "spec_versions", "events", "fleet", "robot_paths", "robot_styles")


class Site:
    """The fleet under test, its client, and what its placeholders stand for."""

    def __init__(self, fleet: Fleet, url: str) -> None:
        self.fleet = fleet
        self.http = httpx.Client(base_url=url, timeout=120)
        self.values: dict[str, str] = {}

    def headers(self, role: str) -> dict[str, str]:
        return {"Authorization": f"Bearer {DEVELOPMENT_TOKENS[role]}"} if role else {}

    def fill(self, data: Any) -> Any:
        text = json.dumps(data) if not isinstance(data, bytes) else data.decode("latin-1")
        for k, v in self.values.items():
            text = text.replace("{" + k + "}", v)
        return json.loads(text) if not isinstance(data, bytes) else text.encode("latin-1")

    def ok(self, method: str, path: str, role: str = "fleet-manager", **kw: Any) -> Any:
        r = self.http.request(method, path, headers=self.headers(role), **kw)
        assert r.status_code < 300, r.text
        return r.json()

    def snapshot(self) -> dict[str, Any]:
        """Digests of every stored table and what the learner holds in memory."""
        db = sqlite3.connect(f"file:{self.fleet.tmp / 'data' / 'prefleet.sqlite3'}?mode=ro", uri=True)
        try:
            out: dict[str, Any] = {
                t: hashlib.sha256(repr(db.execute(f"SELECT * FROM {t} ORDER BY 1, 2").fetchall()).encode()).hexdigest()
                for t in TABLES
            }
        finally:
            db.close()
        out["sessions"] = self.ok("GET", "/sessions", "viewer")
        out["robots"] = self.ok("GET", "/fleet/robots", "viewer")
        out["fleet"] = self.ok("GET", "/fleet/assignments", "viewer")
        return out


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Site, dict[str, Any]]]:
    with open_fleet(tmp_path_factory.mktemp("bad-input")) as fleet:
        fleet.start("spec_store", ["spec-store", "--data-dir", str(fleet.tmp / "data"), *LIMITS], "spec_store", "main")
        fleet.planner("w1")
        fleet.learner()
        s = Site(fleet, fleet.gateway(LIMITS))
        m = s.ok("POST", "/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24})
        pois = [p["name"] for p in m["points_of_interest"]]
        s.values = {"H": m["map_hash"], "P0": pois[0], "P1": pois[3]}
        s.ok("POST", "/specs", json={"spec_id": "wh", "map_hash": m["map_hash"], "geojson": m["sample_spec"]})
        s.ok("POST", "/specs/wh/versions", json={"base_version": 1, "geojson": m["sample_spec"], "message": "again"})
        s.ok("POST", "/specs", json={"spec_id": "empty", "map_hash": m["map_hash"], "geojson": {**GEO, "features": []}})
        body = {"spec_id": "wh", "tasks": [TASK], "strategy": "random", "budget": 3, "session_id": "s1"}
        s.ok("POST", "/sessions", "operator", json=s.fill(body))
        s.ok("POST", "/sessions/s1/answers", "operator", json={"iteration": 1, "choice": "a"})
        one = {"robot_id": "robot-1", "spec_id": "wh", "task": TASK}
        s.ok("PUT", "/fleet/assignments", json=s.fill({"assignments": [one]}))
        back = {"from": "{P1}", "to": "{P0}"}  # s2 holds robot-2 on it; s3 is closed
        held = {**body, "session_id": "s2", "tasks": [back], "robots": {"{P1}->{P0}": ["robot-2"]}}
        s.ok("POST", "/sessions", json=s.fill(held))
        s.ok("POST", "/sessions", "operator", json=s.fill({**body, "session_id": "s3"}))
        s.ok("POST", "/sessions/s3/close", "operator", json={"reason": "done with it"})
        yield s, s.snapshot()


def test_the_corpus_is_large_and_its_cases_distinct() -> None:
    ids = [c.id for c in HTTP] + [c.id for c in BUS]
    assert len(ids) >= 300 and len(set(ids)) == len(ids)


@pytest.mark.parametrize("case", HTTP, ids=[c.id for c in HTTP])
def test_bad_http_requests_are_refused_in_the_error_format_and_change_nothing(
    site: tuple[Site, dict[str, Any]], case: HttpCase
) -> None:
    s, before = site
    kw: dict[str, Any] = {}
    if case.json is not None:
        kw["json"] = s.fill(case.json)
    if case.content is not None:
        kw["content"] = s.fill(case.content)
        kw["headers"] = {"content-type": "application/json"}
    if case.files is not None:
        kw["files"] = case.files
        kw["data"] = case.data or {}
    headers = {**s.headers(case.role), **kw.pop("headers", {}), **case.headers}
    r = s.http.request(case.method, s.fill(case.path.encode()).decode(), headers=headers, **kw)
    assert r.status_code == case.status, r.text[:400]
    body = r.json()
    assert set(body) == {"error"} and set(body["error"]) == {"code", "message", "field"}, body
    assert isinstance(body["error"]["message"], str) and len(body["error"]["message"]) < 400, body
    assert "/tmp" not in r.text and "Traceback" not in r.text
    assert s.snapshot() == before


@pytest.mark.parametrize("case", BUS, ids=[c.id for c in BUS])
def test_bad_bus_payloads_get_an_error_reply_and_change_nothing(
    site: tuple[Site, dict[str, Any]], case: BusCase
) -> None:
    s, before = site
    key = (keys.store if case.service == "store" else keys.learner)(SITE, case.op, _subject(case))
    payload = case.payload if isinstance(case.payload, bytes) else pack(s.fill(case.payload))
    with pytest.raises(PrefleetError) as err:
        unpack(call_raw(s.fleet.session, key, payload, timeout=30))
    assert err.value.code == case.code, err.value.message
    assert s.snapshot() == before


def _subject(case: BusCase) -> str | None:
    from shared.contracts.ops import op_named

    return "admin" if op_named(case.service, case.op).writes else None  # type: ignore[arg-type]
