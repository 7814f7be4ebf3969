"""A bounded schemathesis run against a real gateway and fleet: the API does what it documents.

Schemathesis reads ``/openapi.json`` and sends, for every operation, boundary values of every
documented constraint (its coverage phase) and up to 25 random requests (fuzzing), valid and
invalid, with an administrator's token (every route reachable). ``GET /events`` is left out
(a stream that never ends). A fixed seed makes the run repeatable.

Every check runs: no 5xx; every status, header, content type and body as documented; invalid
input refused; no token refused; a method a path does not serve refused with the right ``Allow``.
All but one: a request valid by the schema may still be refused, for what a schema cannot say
(a task names either points of interest or poses; a spec id that no spec has).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import httpx

from services.gateway.config import DEVELOPMENT_TOKENS
from tests.integration.conftest import Fleet

ADMIN = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['admin']}"}


def test_the_api_does_what_its_schema_says(fleet: Fleet, tmp_path: Path) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    url = fleet.gateway()
    m = httpx.post(f"{url}/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=ADMIN, timeout=60)
    spec = {"spec_id": "wh", "map_hash": m.json()["map_hash"], "geojson": m.json()["sample_spec"]}
    assert httpx.post(f"{url}/specs", json=spec, headers=ADMIN, timeout=60).status_code == 201
    run = subprocess.run(
        [
            *(str(Path(sys.executable).with_name("schemathesis")), "run", f"{url}/openapi.json"),
            *("--checks", "all", "--exclude-checks", "positive_data_acceptance"),
            *("--header", f"Authorization: {ADMIN['Authorization']}"),
            *("--phases", "examples,coverage,fuzzing"),
            # one worker: hypothesis describes strategies with ast, which CPython 3.11 does not make safe
            # across threads ("SystemError: AST constructor recursion depth mismatch", one run in a few)
            *("--max-examples", "25", "--seed", "1", "--workers", "1"),
            *("--generation-database", "none", "--exclude-path", "/events"),
            *("--request-timeout", "60", "--no-color"),
            *("--suppress-health-check", "all", "--report", "junit", "--report-dir", str(tmp_path)),
        ],
        capture_output=True,
        text=True,
        timeout=400,
        check=False,
    )
    assert run.returncode == 0, run.stdout[-6000:] + run.stderr[-2000:]
    assert " passed" in run.stdout and "failed" not in run.stdout.split("Test cases:")[-1], run.stdout[-3000:]
