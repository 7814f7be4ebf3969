"""What a fleet document's reply says it sent, over HTTP.

Real processes: a Zenoh router on loopback, spec_store on SQLite, a planner worker, the learner and
the gateway; the test watches every robot's path on the bus.
"""

from __future__ import annotations

from typing import Any

import httpx
import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from services.launcher import Proc
from tests.integration.conftest import Fleet
from tests.integration.test_learner import Robots

H = {role: {"Authorization": f"Bearer {t}"} for role, t in DEVELOPMENT_TOKENS.items()}


def ok(r: httpx.Response, status: int = 200) -> Any:
    assert r.status_code == status, r.text
    return r.json()


def start(fleet: Fleet) -> tuple[httpx.Client, list[str], Proc]:
    """A fleet with the gateway, the generated warehouse as spec ``wh``: a client, the points of
    interest, the learner's process."""
    fleet.spec_store()
    fleet.planner("w1")
    learner = fleet.learner()
    c = httpx.Client(base_url=fleet.gateway(), timeout=180)
    m = ok(c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=H["fleet-manager"]))
    spec = {"spec_id": "wh", "map_hash": m["map_hash"], "geojson": m["sample_spec"]}
    ok(c.post("/specs", json=spec, headers=H["fleet-manager"]), 201)
    return c, [p["name"] for p in m["points_of_interest"]], learner


def test_a_fleet_documents_reply_counts_the_robots_sent_something(fleet: Fleet) -> None:
    c, pois, _ = start(fleet)
    robots = Robots(fleet.session)
    one = {"robot_id": "robot-1", "spec_id": "wh", "task": {"from": pois[0], "to": pois[3]}}
    two = {"robot_id": "robot-2", "spec_id": "wh", "task": {"from": pois[1], "to": pois[4]}}
    put = lambda *a: ok(c.put("/fleet/assignments", json={"assignments": list(a)}, headers=H["fleet-manager"]))  # noqa: E731
    first = put(one, two)
    assert (first["robots_updated"], first["robots_stopped"]) == (2, [])
    robots.next("robot-1"), robots.next("robot-2")
    same = put(one, two)  # both drive their paths already: nothing is sent
    assert (same["robots_updated"], same["robots_stopped"]) == (0, [])
    with pytest.raises(AssertionError):
        robots.next("robot-1", timeout=2)
    moved = put({**one, "task": {"from": pois[2], "to": pois[5]}}, two)  # robot-1 gets a new task
    assert (moved["robots_updated"], moved["robots_stopped"]) == (1, [])
    assert robots.next("robot-1").task_id == f"{pois[2]}->{pois[5]}"
    dropped = put(two)  # robot-1 is told to stop, robot-2 keeps its path
    assert (dropped["robots_updated"], dropped["robots_stopped"]) == (1, ["robot-1"])
    assert robots.next("robot-1").poses.shape == (0, 4)
    assert put(two)["robots_stopped"] == []  # told once
