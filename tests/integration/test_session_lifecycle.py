"""A session's robots and its end over HTTP and the bus: held until accepted or closed, released then,
and still so after the learner is killed; and what a fleet document's reply says it sent.

Real processes: a Zenoh router on loopback, spec_store on SQLite, a planner worker, the learner and
the gateway; the test watches every robot's path on the bus.
"""

from __future__ import annotations

from typing import Any

import httpx
import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from services.launcher import Proc
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.errors import Conflict
from tests.integration.conftest import Fleet
from tests.integration.test_learner import Robots

H = {role: {"Authorization": f"Bearer {t}"} for role, t in DEVELOPMENT_TOKENS.items()}
FM = "dev-fleet-manager via gateway"  # the author the learner records for the fleet manager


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


def test_a_session_holds_its_robots_until_it_is_closed_or_accepted_even_across_a_restart(fleet: Fleet) -> None:
    c, pois, learner = start(fleet)
    robots = Robots(fleet.session)
    t0, t1 = {"from": pois[0], "to": pois[3]}, {"from": pois[1], "to": pois[4]}
    id0, id1 = f"{pois[0]}->{pois[3]}", f"{pois[1]}->{pois[4]}"
    fleet_doc = {"assignments": [{"robot_id": "robot-1", "spec_id": "wh", "task": t0}]}
    ok(c.put("/fleet/assignments", json=fleet_doc, headers=H["fleet-manager"]))
    fleet_path = robots.next("robot-1")
    base = {"spec_id": "wh", "strategy": "deterministic", "budget": 3, "publish": "at once"}
    # robot-1 drives t0 in the fleet too (the session's to move); robot-3 has no fleet task
    a = ok(
        c.post(
            "/sessions",
            json={**base, "session_id": "a", "tasks": [t0], "robots": {id0: ["robot-1", "robot-3"]}},
            headers=H["fleet-manager"],
        ),
        201,
    )
    assert a["state"] == "open" and a["pending"] is not None
    taken = c.post(
        "/sessions",
        json={**base, "session_id": "b", "tasks": [t1], "robots": {id1: ["robot-3"]}},
        headers=H["fleet-manager"],
    )
    assert taken.status_code == 409 and taken.json()["error"]["field"] == f"robots.{id1}[0]", taken.text
    assert "held by session a" in taken.json()["error"]["message"]
    stored = ok(c.get("/fleet/assignments", headers=H["viewer"]))
    moved = c.put(
        "/fleet/assignments",
        json={"assignments": [*fleet_doc["assignments"], {"robot_id": "robot-3", "spec_id": "wh", "task": t1}]},
        headers=H["fleet-manager"],
    )
    assert moved.status_code == 409 and moved.json()["error"]["field"] == "assignments[1].robot_id", moved.text
    assert ok(c.get("/fleet/assignments", headers=H["viewer"])) == stored  # refused whole: nothing stored
    s = ok(c.post("/sessions/a/answers", json={"iteration": 1, "choice": "b"}, headers=H["operator"]))
    preferred = robots.next("robot-1", where=lambda m: "preferred" in m.reason)  # a path nobody accepted
    assert preferred.times[-1] == pytest.approx(s["best"][0]["travel_time"])
    robots.next("robot-3", where=lambda m: "preferred" in m.reason)
    for role in ("operator", "viewer"):  # an operator may close a session, but not one that moves robots
        denied = c.post("/sessions/a/close", json={"reason": "wrong tasks"}, headers=H[role])
        assert denied.status_code == 403 and denied.json()["error"]["code"] == "forbidden", (role, denied.text)
    closed = ok(c.post("/sessions/a/close", json={"reason": "wrong tasks"}, headers=H["fleet-manager"]))
    assert closed["state"] == "closed" and closed["done"] and closed["pending"] is None
    assert closed["closure"]["by"] == FM and closed["closure"]["reason"] == "wrong tasks"
    back = robots.next("robot-1", where=lambda m: "closed" in m.reason)
    assert back.reason == f"session a was closed by {FM}: back to its fleet task"
    assert back.times[-1] == pytest.approx(fleet_path.times[-1]) and back.task_id == id0
    stop = robots.next("robot-3", where=lambda m: "closed" in m.reason)
    assert stop.poses.shape == (0, 4) and stop.reason == f"session a was closed by {FM}: no task in the fleet"
    late = c.post("/sessions/a/answers", json={"iteration": 2, "choice": "a"}, headers=H["operator"])
    assert late.status_code == 409 and "session a is closed (closed by" in late.json()["error"]["message"], late.text
    refused = c.post("/sessions/a/accept", headers=H["fleet-manager"])
    assert refused.status_code == 409 and "closed session cannot be accepted" in refused.text
    # robot-3 is free: session b may name it; accepting b releases it again
    b = ok(
        c.post(
            "/sessions",
            json={**base, "session_id": "b", "budget": 1, "tasks": [t1], "robots": {id1: ["robot-3"]}},
            headers=H["fleet-manager"],
        ),
        201,
    )
    assert b["pending"] is not None
    done = ok(c.post("/sessions/b/answers", json={"iteration": 1, "choice": "a"}, headers=H["operator"]))
    assert done["state"] == "done"  # done, not accepted: it still holds robot-3
    held = c.post(
        "/sessions",
        json={**base, "session_id": "c", "tasks": [t1], "robots": {id1: ["robot-3"]}},
        headers=H["fleet-manager"],
    )
    assert held.status_code == 409 and "held by session b" in held.text
    version = ok(c.post("/sessions/b/accept", headers=H["fleet-manager"]), 201)
    view = ok(c.get("/sessions/b", headers=H["viewer"]))
    assert view["state"] == "accepted" and view["accepted"] == {
        "version": version["version"],
        "by": FM,
        "at": version["created_at"],
    }
    listed = {x["session_id"]: x for x in ok(c.get("/sessions", headers=H["viewer"]))}
    assert (listed["a"]["state"], listed["b"]["state"], listed["b"]["accepted_version"]) == ("closed", "accepted", 2)
    ok(
        c.post(
            "/sessions",
            json={**base, "session_id": "c", "tasks": [t1], "robots": {id1: ["robot-3"]}},
            headers=H["fleet-manager"],
        ),
        201,
    )
    # the learner is killed: the ends are in the log, so a and b hold nothing and c holds robot-3
    fleet.kill(learner, "learner")
    fleet.learner()
    after = {x["session_id"]: x["state"] for x in ok(c.get("/sessions", headers=H["viewer"]))}
    assert after == {"a": "closed", "b": "accepted", "c": "open"}
    assert ok(c.get("/sessions/a", headers=H["viewer"]))["closure"] == closed["closure"]
    again = c.post(
        "/sessions",
        json={**base, "session_id": "d", "tasks": [t1], "robots": {id1: ["robot-3"]}},
        headers=H["fleet-manager"],
    )
    assert again.status_code == 409 and "held by session c" in again.text
    with pytest.raises(Conflict, match="session a is closed"):
        fleet.call(60)(ops.SESSION_ANSWER, ln.SessionAnswer(session_id="a", iteration=2, choice="a", role="operator"))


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
