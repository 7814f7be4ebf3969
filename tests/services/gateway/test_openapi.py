"""The API's own description: every error status documented with the one error body, the
parameters with the constraints the contracts enforce, and a 405 that names every method."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from services.gateway.app import create_app
from services.gateway.config import DEVELOPMENT_TOKENS, development_config
from services.gateway.openapi import ERROR_SCHEMA, ErrorBody, statuses

ADMIN = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['admin']}"}


@pytest.fixture(scope="module")
def schema() -> dict[str, Any]:
    return create_app(development_config(), lambda: None).openapi()  # type: ignore[arg-type,return-value]


def operations(schema: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    return [(p, m, op) for p, ops in schema["paths"].items() for m, op in ops.items()]


def test_every_error_status_is_documented_with_the_one_error_body(schema: dict[str, Any]) -> None:
    assert "HTTPValidationError" not in schema["components"]["schemas"]  # FastAPI's body, never sent
    for path, method, op in operations(schema):
        for code, response in op["responses"].items():
            if code.startswith("2") or (path == "/ready" and code == "503"):
                continue
            ref = response["content"]["application/json"]["schema"]["$ref"]
            assert ref.endswith(f"/{ERROR_SCHEMA}"), (method, path, code)


def test_the_statuses_follow_what_an_operation_has(schema: dict[str, Any]) -> None:
    ops = {(p, m): op for p, m, op in operations(schema)}
    answer = ops[("/sessions/{session_id}/answers", "post")]
    assert statuses("/sessions/{session_id}/answers", "post", answer) == [
        "401",
        "403",
        "404",
        "409",
        "413",
        "422",
        "503",
    ]
    assert set(ops[("/specs", "get")]["responses"]) == {"200", "401", "403", "503"}  # a list: no id, no body
    assert set(ops[("/health", "get")]["responses"]) == {"200"}  # the gateway alone, no token
    assert "401" not in ops[("/ready", "get")]["responses"]


def test_path_parameters_carry_the_contracts_constraints(schema: dict[str, Any]) -> None:
    def param(path: str, name: str) -> dict[str, Any]:
        op = next(iter(schema["paths"][path].values()))
        return next(p["schema"] for p in op["parameters"] if p["name"] == name)  # type: ignore[no-any-return]

    assert param("/sessions/{session_id}", "session_id")["pattern"].startswith("^[A-Za-z0-9]")
    assert param("/specs/{spec_id}/versions/{version}", "version")["minimum"] == 1
    assert param("/maps/{map_hash}", "map_hash")["minLength"] == 64
    assert param("/specs/{spec_id}/diff", "a")["minimum"] == 1


@pytest.fixture(scope="module")
def client() -> TestClient:
    return TestClient(create_app(development_config(), lambda: None))  # type: ignore[arg-type,return-value]


@pytest.mark.parametrize(
    ("method", "path", "allow"),
    [
        ("OPTIONS", "/specs", "GET, POST"),
        ("GET", "/maps/generate", "POST"),
        ("DELETE", "/fleet/assignments", "GET, PUT"),
    ],
)
def test_a_method_not_allowed_names_every_method_of_the_path(
    client: TestClient, method: str, path: str, allow: str
) -> None:
    r = client.request(method, path, headers=ADMIN)
    assert r.status_code == 405, r.text
    assert r.headers["allow"] == allow
    ErrorBody.model_validate(r.json())


@pytest.mark.parametrize(
    ("body", "field"),
    [({"seed": False}, "seed"), ({"seed": "7"}, "seed"), ({"width_m": "44"}, "width_m")],
)
def test_a_body_value_of_another_type_is_refused_not_coerced(
    client: TestClient, body: dict[str, Any], field: str
) -> None:
    r = client.post("/maps/generate", headers=ADMIN, json=body)
    assert r.status_code == 422, r.text
    assert ErrorBody.model_validate(r.json()).error.field == field


def test_a_malformed_id_in_the_path_is_refused_naming_it(client: TestClient) -> None:
    r = client.get("/specs/-bad/versions/0", headers=ADMIN)
    assert r.status_code == 422
    assert r.json()["error"]["field"] in ("spec_id", "version")
