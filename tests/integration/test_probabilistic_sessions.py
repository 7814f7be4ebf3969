"""Every probabilistic strategy end to end: HTTP -> gateway -> learner -> planner pool, a simulated operator.

One fleet (real router, spec_store on SQLite, two planner workers, the learner, the gateway)
serves all strategies; each session has two tasks and a budget of four answers, answered by a
deterministic operator with hidden weights. The approved paths never get worse for that
operator, the status carries the posterior summary, and the accepted version holds the revision.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from tests.integration.conftest import open_fleet

STRATEGIES = ("merr", "regret", "regret-incremental", "mvr", "entropy")
H = {role: {"Authorization": f"Bearer {t}"} for role, t in DEVELOPMENT_TOKENS.items()}


@pytest.fixture(scope="module")
def gateway(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[httpx.Client, dict[str, object]]]:
    tmp: Path = tmp_path_factory.mktemp("probabilistic")
    with open_fleet(tmp) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
        fleet.planner("w2")
        fleet.learner()
        c = httpx.Client(base_url=fleet.gateway(), timeout=180)
        m = c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=H["fleet-manager"])
        assert m.status_code == 200, m.text
        yield c, m.json()


@pytest.mark.parametrize("name", STRATEGIES)
def test_a_probabilistic_session_over_http(gateway: tuple[httpx.Client, dict[str, object]], name: str) -> None:
    c, m = gateway
    spec_id = f"p-{name}"
    body = {"spec_id": spec_id, "map_hash": m["map_hash"], "geojson": m["sample_spec"]}
    assert c.post("/specs", json=body, headers=H["fleet-manager"]).status_code == 201
    tasks = [{"from": "dock-1", "to": "rack-3b"}, {"from": "dock-4", "to": "rack-2a"}]
    r = c.post(
        "/sessions",
        json={
            "spec_id": spec_id,
            "strategy": name,
            "tasks": tasks,
            "budget": 4,
            "seed": 3,
            **({"p_hat": 0.9} if name in ("merr", "regret", "regret-incremental") else {}),
        },
        headers=H["operator"],
    )
    assert r.status_code == 201, r.text
    s = r.json()
    sid = s["session_id"]
    assert s["strategy"] == name
    constant_accuracy = name in ("merr", "regret", "regret-incremental")
    assert s["params"]["p_hat"] == 0.9 if constant_accuracy else "p_hat" not in s["params"]
    signs = np.array([c["sign"] for c in s["constraints"]])
    rng = np.random.default_rng(11)
    w_user = np.where(signs > 0, rng.uniform(0, 10, signs.size), 0.0)
    answers = 0
    while True:
        q = c.get(f"/sessions/{sid}/query", headers=H["operator"]).json()
        if q["done"] or q["query"] is None:
            break
        a, b = q["query"]["a"], q["query"]["b"]
        ca = a["travel_time"] + np.dot(a["phi"], w_user)
        cb = b["travel_time"] + np.dot(b["phi"], w_user)
        assert (a["travel_time"], a["phi"]) != (b["travel_time"], b["phi"])  # never two equivalent paths
        choice = "a" if ca <= cb else "b"
        r = c.post(
            f"/sessions/{sid}/answers",
            json={"iteration": q["query"]["iteration"], "choice": choice},
            headers=H["operator"],
        )
        assert r.status_code == 200, r.text
        answers += 1
    assert answers >= 1
    status = c.get(f"/sessions/{sid}", headers=H["viewer"]).json()
    assert "v" not in status  # the bus' schema version stays on the bus
    post = status["posterior"]
    assert len(post["mean"]) == len(post["std"]) == signs.size
    assert all(sd >= 0 for sd in post["std"])
    if name == "merr":
        assert status["regions"] and all(0 <= g["posterior"] <= 1 for g in status["regions"])
    p0 = c.post("/plan", json={"spec_id": spec_id, "version": 1, "tasks": tasks}, headers=H["operator"]).json()["paths"]
    for best, first in zip(status["best"], p0, strict=True):
        cost = best["travel_time"] + np.dot(best["phi"], w_user)
        assert cost <= first["travel_time"] + np.dot(first["phi"], w_user) + 1e-6
    revised = c.get(f"/sessions/{sid}/revised-spec", headers=H["viewer"]).json()
    assert [x["posterior_std"] for x in revised["constraints"]] == pytest.approx(post["std"])
    accepted = c.post(f"/sessions/{sid}/accept", headers=H["fleet-manager"])
    assert accepted.status_code == 201, accepted.text
    written = [r if w is None else w for w, r in zip(accepted.json()["weights"], revised["weights"], strict=True)]
    assert written == pytest.approx(revised["weights"])  # None: kept at its written weight
