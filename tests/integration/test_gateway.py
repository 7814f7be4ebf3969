"""The HTTP API on a real uvicorn process, against the services on a real router."""

from __future__ import annotations

import json
from typing import Any

import httpx

from services.gateway.config import DEVELOPMENT_TOKENS
from services.launcher import Proc
from tests.integration.conftest import Fleet, wait_for

MANAGER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['fleet-manager']}"}
OPERATOR = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['operator']}"}
VIEWER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['viewer']}"}
ADMIN = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['admin']}"}


def ok(r: httpx.Response, status: int = 200) -> Any:
    assert r.status_code == status, r.text
    return r.json()


def test_spec_lifecycle_plan_and_session_over_http(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    url = fleet.gateway()
    c = httpx.Client(base_url=url, timeout=120)
    m = ok(c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=MANAGER))
    spec = ok(
        c.post(
            "/specs", json={"spec_id": "wh", "map_hash": m["map_hash"], "geojson": m["sample_spec"]}, headers=MANAGER
        ),
        201,
    )
    assert spec["version"] == 1 and spec["author"] == "dev-fleet-manager via gateway"
    pois = [p["name"] for p in m["points_of_interest"]]
    plan = ok(c.post("/plan", json={"spec_id": "wh", "tasks": [{"from": pois[0], "to": pois[5]}]}, headers=OPERATOR))
    [path] = plan["paths"]
    assert path["travel_time"] > 0 and path["violations"] == [] and len(path["poses"]) == len(path["times"])
    # a task that starts in the wall: the error names that task's end, as the request wrote it
    wall = {"start": {"x": 0.1, "y": 0.1}, "goal": {"x": 18.0, "y": 12.0}}
    r = c.post("/plan", json={"spec_id": "wh", "tasks": [{"from": pois[0], "to": pois[5]}, wall]}, headers=OPERATOR)
    assert r.status_code == 422 and r.json()["error"]["field"] == "tasks[1].start", r.text
    assert "inside an obstacle" in r.json()["error"]["message"]
    walled = {"spec_id": "wh", "tasks": [{"from": pois[0], "to": pois[5]}, wall], "budget": 2}
    r = c.post("/sessions", json=walled, headers=OPERATOR)
    assert r.status_code == 422 and r.json()["error"]["field"] == "tasks[1].start", r.text
    assert ok(c.get("/sessions", headers=VIEWER)) == []  # refused before anything was logged
    # versions, diff, revert
    geo = m["sample_spec"]
    edited = {**geo, "features": geo["features"][1:]}
    v2 = ok(
        c.post(
            "/specs/wh/versions", json={"base_version": 1, "geojson": edited, "message": "drop one"}, headers=MANAGER
        ),
        201,
    )
    assert v2["version"] == 2 and v2["parent"] == 1
    stale = c.post("/specs/wh/versions", json={"base_version": 1, "geojson": edited}, headers=MANAGER)
    assert stale.status_code == 409 and stale.json()["error"]["code"] == "conflict"
    assert stale.json()["error"]["field"] == "base_version"  # across the bus from spec_store
    d = ok(c.get("/specs/wh/diff", params={"a": 1, "b": 2}, headers=VIEWER))
    assert d["removed"] == [geo["features"][0]["id"]] and d["added"] == [] and d["changed"] == []
    v3 = ok(c.post("/specs/wh/revert", json={"to_version": 1}, headers=MANAGER), 201)
    assert v3["version"] == 3 and v3["geojson"] == spec["geojson"]
    assert [v["version"] for v in ok(c.get("/specs/wh/versions", headers=VIEWER))] == [1, 2, 3]
    first = c.get("/specs/wh/versions", params={"limit": 2}, headers=VIEWER)  # a page at a time
    assert [v["version"] for v in ok(first)] == [1, 2]
    assert first.headers["link"] == '</specs/wh/versions?after=2&limit=2>; rel="next"'
    last = c.get("/specs/wh/versions", params={"after": 2, "limit": 2}, headers=VIEWER)
    assert [v["version"] for v in ok(last)] == [3] and "link" not in last.headers
    for params, field in (({"limit": 0}, "limit"), ({"limit": 1001}, "limit"), ({"after": -1}, "after")):
        r = c.get("/specs/wh/versions", params=params, headers=VIEWER)
        assert r.status_code == 422, r.text
        one_sentence(r.json()["error"], field)
    r = c.get("/specs/nope/versions", params={"after": 2, "limit": 2}, headers=VIEWER)
    assert r.status_code == 404, r.text
    # a learning session
    s = ok(
        c.post(
            "/sessions",
            json={
                "spec_id": "wh",
                "tasks": [{"from": pois[0], "to": pois[5]}, {"from": pois[2], "to": pois[7]}],
                "budget": 3,
                "seed": 1,
            },
            headers=OPERATOR,
        ),
        201,
    )
    sid = s["session_id"]
    # an operator may not write a version through a modification either (spec.write): robots would drive it
    wipe = {"base_version": 3, "geojson": {**geo, "features": []}, "message": "no rules"}
    r = c.post(f"/sessions/{sid}/modifications", json=wipe, headers=OPERATOR)
    assert r.status_code == 403 and r.json()["error"]["code"] == "forbidden", r.text
    assert "create and edit specifications" in r.json()["error"]["message"]
    assert [v["version"] for v in ok(c.get("/specs/wh/versions", headers=VIEWER))] == [1, 2, 3]
    # a fleet manager's version the session could not continue under is refused before it is written
    r = c.post(f"/sessions/{sid}/modifications", json=wipe, headers=MANAGER)
    assert r.status_code == 422 and r.json()["error"]["field"] == "geojson", r.text
    assert "at least one rule to learn" in r.json()["error"]["message"]
    assert [v["version"] for v in ok(c.get("/specs/wh/versions", headers=VIEWER))] == [1, 2, 3]
    for i in range(1, 4):
        q = ok(c.get(f"/sessions/{sid}/query", headers=OPERATOR))
        if q["done"]:
            break
        assert q["query"]["iteration"] == i and {"a", "b"} <= set(q["query"])
        ok(c.post(f"/sessions/{sid}/answers", json={"iteration": i, "choice": "b"}, headers=OPERATOR))
    revised = ok(c.get(f"/sessions/{sid}/revised-spec", headers=VIEWER))
    assert len(revised["constraints"]) == len(s["constraints"]) and revised["iteration"] >= 1
    assert {r["rule_id"] for r in revised["rules"]} == {c["rule_id"] for c in s["constraints"]}
    status = ok(c.get(f"/sessions/{sid}", headers=VIEWER))
    accepted = ok(c.post(f"/sessions/{sid}/accept", headers=MANAGER), 201)
    assert accepted["version"] == 4 and accepted["parent"] == 3
    # what is written is the revision; a weight it keeps at the rule's written value is stored as not learned
    written = [r if w is None else w for w, r in zip(accepted["weights"], revised["weights"], strict=True)]
    assert written == revised["weights"]
    assert status["iteration"] == revised["iteration"]
    again = c.post(f"/sessions/{sid}/accept", headers=MANAGER)
    assert again.status_code == 409  # the spec has moved on from the version the session learned on
    # an edit keeps the learned weights of the rules it does not change; the changed rule's are written again
    slower = [
        {**f, "properties": {**f["properties"], "max_speed": 0.4}} if f["id"] == "dock-apron" else f
        for f in accepted["geojson"]["features"]
    ]
    v5 = ok(
        c.post(
            "/specs/wh/versions",
            json={"base_version": 4, "geojson": {**accepted["geojson"], "features": slower}},
            headers=MANAGER,
        ),
        201,
    )
    rules = [k["rule_id"] for k in s["constraints"]]
    assert "dock-apron" in rules
    carried = v5["weights"] or [None] * len(rules)  # None: no learned weight is kept
    assert carried == [None if r == "dock-apron" else w for r, w in zip(rules, accepted["weights"], strict=True)]
    d = ok(c.get("/specs/wh/diff", params={"a": 4, "b": 5}, headers=VIEWER))
    assert d["changed"] == ["dock-apron"] and {w["rule_id"] for w in d["weights"]} == {"dock-apron"}
    assert all(w["new"] is None for w in d["weights"])


def test_errors_name_the_field_and_never_change_stored_data(fleet: Fleet) -> None:
    fleet.spec_store()
    url = fleet.gateway()
    c = httpx.Client(base_url=url, timeout=60)
    m = ok(c.post("/maps/generate", json={}, headers=MANAGER))
    bowtie = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"kind": "avoid_zone"},
                "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]]},
            }
        ],
    }
    r = c.post("/specs", json={"spec_id": "bad", "map_hash": m["map_hash"], "geojson": bowtie}, headers=MANAGER)
    assert r.status_code == 422
    assert r.json()["error"]["field"] == "features[0].geometry.coordinates"
    assert ok(c.get("/specs", headers=VIEWER)) == []
    r = c.get("/specs/nope", headers=VIEWER)
    assert r.status_code == 404 and r.json()["error"]["code"] == "not_found"
    assert r.json()["error"]["message"] == "spec 'nope' not found"
    r = c.post("/maps/generate", json={"width_m": 5}, headers=MANAGER)
    assert r.status_code == 422 and r.json()["error"]["field"] == "width_m"
    r = c.post("/sessions", json={"spec_id": "x", "tasks": [{"from": "a", "to": "b"}]}, headers=OPERATOR)
    assert r.status_code == 404  # no such spec, and the learner is not even asked

    def seen_store() -> httpx.Response | None:
        r = c.get("/ready")  # from the services' tokens: spec_store's reaches the gateway a moment after it starts
        return r if r.json()["services"]["spec_store"] else None

    ready = wait_for(seen_store, 30, "the gateway to see spec_store")
    assert ready.status_code == 503  # the learner and planners are not there
    spec = ok(
        c.post(
            "/specs", json={"spec_id": "wh", "map_hash": m["map_hash"], "geojson": m["sample_spec"]}, headers=MANAGER
        ),
        201,
    )
    r = c.post("/sessions", json={"spec_id": "wh", "tasks": [{"from": "dock-1", "to": "dock-2"}]}, headers=OPERATOR)
    assert r.status_code == 503 and int(r.headers["Retry-After"]) >= 1  # no learner on the bus: never a hang
    assert spec["version"] == 1


def one_sentence(error: dict[str, Any], field: str) -> str:
    """The message names the field once, says what was expected once, and shows no server path."""
    msg = str(error["message"])
    assert error["field"] == field, error
    assert msg.count(field) == 1 and msg.count("expected") <= 1 and msg.count(" not found") <= 1, msg
    assert ". " not in msg and "\n" not in msg and "/tmp" not in msg and "Traceback" not in msg, msg
    return msg


def test_an_error_is_one_sentence_naming_the_field(fleet: Fleet) -> None:
    fleet.spec_store()
    url = fleet.gateway()
    c = httpx.Client(base_url=url, timeout=60)
    m = ok(c.post("/maps/generate", json={}, headers=MANAGER))

    def spec_with(feature: dict[str, Any]) -> dict[str, Any]:
        geo = {"type": "FeatureCollection", "features": [feature]}
        r = c.post("/specs", json={"spec_id": "bad", "map_hash": m["map_hash"], "geojson": geo}, headers=MANAGER)
        assert r.status_code == 422, r.text
        return dict(r.json()["error"])

    square = {"type": "Polygon", "coordinates": [[[1, 1], [3, 1], [3, 3], [1, 3], [1, 1]]]}
    kind = one_sentence(
        spec_with({"type": "Feature", "properties": {"kind": "no_parking"}, "geometry": square}),
        "features[0].properties.kind",
    )
    assert "avoid_zone" in kind and "'no_parking'" in kind
    bowtie = {"type": "Polygon", "coordinates": [[[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]]}
    crossing = one_sentence(
        spec_with({"type": "Feature", "properties": {"kind": "avoid_zone"}, "geometry": bowtie}),
        "features[0].geometry.coordinates",
    )
    assert "intersection" in crossing.lower()
    r = c.get("/specs/warehouse", headers=VIEWER)
    assert r.status_code == 404 and r.json()["error"]["message"] == "spec 'warehouse' not found"
    assert ok(c.get("/specs", headers=VIEWER)) == []  # nothing was stored


def test_map_upload_and_robot_assignments_over_http(fleet: Fleet) -> None:
    import queue

    from shared import keys
    from shared.contracts.base import decode
    from shared.contracts.events import RobotPathMsg
    from shared.sites.depot import DEPOT_DIR
    from tests.integration.conftest import SITE

    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    url = fleet.gateway()
    c = httpx.Client(base_url=url, timeout=120)
    files = [
        ("files", ("depot.yaml", (DEPOT_DIR / "depot.yaml").read_bytes())),
        ("files", ("depot.pgm", (DEPOT_DIR / "depot.pgm").read_bytes())),
    ]
    depot = ok(c.post("/maps", files=files, headers=MANAGER))
    assert (depot["rows"], depot["cols"], depot["resolution"]) == (307, 604, 0.05) and depot["created"]
    # stored once by content: uploaded again under another name, the answer is the stored map
    renamed = [("files", ("yard.yaml", (DEPOT_DIR / "depot.yaml").read_bytes())), files[1]]
    again = ok(c.post("/maps", files=renamed, headers=MANAGER))
    assert (again["map_hash"], again["name"], again["created"]) == (depot["map_hash"], "depot", False)
    assert again["lattice"] == depot["lattice"]
    finer = {**depot["lattice"], "step_m": depot["lattice"]["step_m"] / 2}
    refused = c.post("/maps", files=files, data={"lattice": json.dumps(finer)}, headers=MANAGER)
    assert refused.status_code == 409 and refused.json()["error"]["field"] == "lattice", refused.text
    assert f"step_m {depot['lattice']['step_m']} stored, {finer['step_m']} given" in refused.text
    grid = ok(c.get(f"/maps/{depot['map_hash']}", headers=VIEWER))
    assert len(grid["cells"]) > 0 and grid["map_hash"] == depot["map_hash"]
    assert (grid["name"], grid["lattice"]) == ("depot", depot["lattice"])  # the refused upload changed nothing
    movingai = "type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n"
    hall = ok(
        c.post("/maps", files=[("files", ("hall.map", movingai.encode()))], data={"resolution": "0.5"}, headers=MANAGER)
    )
    assert (hall["rows"], hall["cols"], hall["resolution"]) == (3, 4, 0.5)
    bad = c.post("/maps", files=[("files", ("bad.map", b"type octile\nheight 1\nwidth 2\nmap\n.x\n"))], headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"].startswith("bad.map:line 5 column 2")
    assert "/tmp" not in bad.text and "prefleet-upload" not in bad.text  # never a server path
    assert c.post("/maps", files=[("files", ("notes.txt", b"hi"))], headers=MANAGER).status_code == 422
    # robots assigned over HTTP receive their paths on the bus
    m = ok(c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=MANAGER))
    ok(
        c.post(
            "/specs", json={"spec_id": "wh", "map_hash": m["map_hash"], "geojson": m["sample_spec"]}, headers=MANAGER
        ),
        201,
    )
    inbox: queue.Queue[RobotPathMsg] = queue.Queue()
    sub = fleet.session.declare_subscriber(
        keys.robot_path(SITE, "r9"), lambda s: inbox.put(decode(s.payload.to_bytes(), RobotPathMsg))
    )
    pois = [p["name"] for p in m["points_of_interest"]]
    body = {"assignments": [{"robot_id": "r9", "spec_id": "wh", "task": {"from": pois[1], "to": pois[4]}}]}
    reply = ok(c.put("/fleet/assignments", json=body, headers=MANAGER))
    assert reply["robots_updated"] == 1
    msg = inbox.get(timeout=30)
    assert msg.task_id == f"{pois[1]}->{pois[4]}" and msg.spec_version == 1
    assert ok(c.get("/fleet/assignments", headers=VIEWER))["assignments"][0]["robot_id"] == "r9"
    unknown = c.put(
        "/fleet/assignments",
        json={"assignments": [{"robot_id": "r9", "spec_id": "wh", "task": {"from": "nowhere", "to": pois[0]}}]},
        headers=MANAGER,
    )
    assert unknown.status_code == 422 and unknown.json()["error"]["field"] == "assignments[0].task.from"
    sub.undeclare()


def test_a_deterministic_session_with_a_simulated_operator_over_http(fleet: Fleet) -> None:
    import numpy as np

    fleet.spec_store()
    fleet.planner("w1")
    fleet.planner("w2")
    learner = fleet.learner()
    url = fleet.gateway()
    c = httpx.Client(base_url=url, timeout=120)
    m = ok(c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=MANAGER))
    ok(
        c.post(
            "/specs", json={"spec_id": "wh", "map_hash": m["map_hash"], "geojson": m["sample_spec"]}, headers=MANAGER
        ),
        201,
    )
    pois = [p["name"] for p in m["points_of_interest"]]
    tasks = [{"from": pois[i], "to": pois[-1 - i]} for i in range(4)]
    s = ok(
        c.post(
            "/sessions",
            json={
                "spec_id": "wh",
                "strategy": "deterministic",
                "policy": "minSearch",
                "subset": 3,
                "tasks": tasks,
                "budget": 8,
                "seed": 2,
            },
            headers=OPERATOR,
        ),
        201,
    )
    assert s["params"]["subset"] == 3 and s["strategy"] == "deterministic" and s["params"]["policy"] == "minSearch"
    signs = np.array([c["sign"] for c in s["constraints"]])
    rng = np.random.default_rng(4)
    lo = np.array([c["lower"] for c in s["constraints"]])
    w_user = np.where(signs > 0, rng.uniform(0, 15, signs.size), rng.uniform(0.5, 1.0, signs.size) * lo)
    answers = 0
    view = s
    while not view["done"] and view["pending"] is not None:
        q = view["pending"]  # every answer's reply carries the next query
        a, b = q["a"], q["b"]
        ca = a["travel_time"] + np.dot(a["phi"], w_user)
        cb = b["travel_time"] + np.dot(b["phi"], w_user)
        choice = "same" if abs(ca - cb) < 1e-9 else ("a" if ca < cb else "b")
        body = {"iteration": q["iteration"], "choice": choice}
        view = ok(c.post(f"/sessions/{s['session_id']}/answers", json=body, headers=OPERATOR))
        answers += 1
    assert view["ended_because"]  # a reason in words why the session ended
    assert answers >= 1
    revised = ok(c.get(f"/sessions/{s['session_id']}/revised-spec", headers=VIEWER))
    assert revised["conflicts"] == []
    for rule, w in zip(revised["constraints"], w_user, strict=True):
        lo_i, hi_i = rule["interval"]
        assert lo_i - 1e-6 <= w <= hi_i + 1e-6, rule  # the answers never cut off the operator's own weights
    status = ok(c.get(f"/sessions/{s['session_id']}", headers=VIEWER))
    p0 = ok(c.post("/plan", json={"spec_id": "wh", "version": 1, "tasks": tasks}, headers=OPERATOR))["paths"]
    for best, first in zip(status["best"], p0, strict=True):  # approving never makes a task worse for the user
        cost = best["travel_time"] + np.dot(best["phi"], w_user)
        assert cost <= first["travel_time"] + np.dot(first["phi"], w_user) + 1e-6
    accepted = ok(c.post(f"/sessions/{s['session_id']}/accept", headers=MANAGER), 201)
    written = [r if w is None else w for w, r in zip(accepted["weights"], revised["weights"], strict=True)]
    assert written == revised["weights"]
    assert (
        c.post(
            "/sessions",
            json={"spec_id": "wh", "strategy": "random", "policy": "minSearch", "tasks": tasks},
            headers=OPERATOR,
        ).status_code
        == 422
    )
    pages_of_sessions(fleet, c, learner, accepted=s["session_id"], tasks=tasks[:1])


def pages_of_sessions(fleet: Fleet, c: httpx.Client, learner: Proc, *, accepted: str, tasks: list[Any]) -> None:
    """GET /sessions pages with a cursor (the whole history came in one reply), and a restarted
    learner lists the accepted session from its summary and serves it."""
    body = {"spec_id": "wh", "strategy": "deterministic", "tasks": tasks, "budget": 2}
    for seed in (3, 4):
        ok(c.post("/sessions", json={**body, "seed": seed}, headers=OPERATOR), 201)
    every = ok(c.get("/sessions", headers=VIEWER))
    ids = [x["session_id"] for x in every]
    assert len(ids) == 3 and ids == sorted(ids) and accepted in ids
    first = c.get("/sessions", params={"limit": 2}, headers=VIEWER)
    assert [x["session_id"] for x in ok(first)] == ids[:2]
    assert first.headers["link"] == f'</sessions?after={ids[1]}&limit=2>; rel="next"'
    last = c.get("/sessions", params={"after": ids[1], "limit": 2}, headers=VIEWER)
    assert [x["session_id"] for x in ok(last)] == ids[2:] and "link" not in last.headers
    assert ok(c.get("/sessions", params={"after": ids[2]}, headers=VIEWER)) == []
    for params, field in (({"limit": 0}, "limit"), ({"limit": 1001}, "limit"), ({"after": "../x"}, "after")):
        r = c.get("/sessions", params=params, headers=VIEWER)
        assert r.status_code == 422, r.text
        one_sentence(r.json()["error"], field)
    fleet.kill(learner, "learner")
    fleet.learner()
    wait_for(lambda: c.get("/sessions", headers=VIEWER).status_code == 200, 30, "the restarted learner listing")
    assert ok(c.get("/sessions", headers=VIEWER)) == every
    status = ok(c.get(f"/sessions/{accepted}", headers=VIEWER))
    assert status["state"] == "accepted" and status["accepted"]["version"] == 2


def test_ready_follows_the_services_liveliness(fleet: Fleet) -> None:
    """/ready answers from the tokens the gateway follows: all up gives 200, a killed learner gives 503."""
    fleet.spec_store()
    fleet.planner("w1")
    learner = fleet.learner()
    url = fleet.gateway()
    c = httpx.Client(base_url=url, timeout=30)

    def ready_is(status: int) -> dict[str, Any] | None:
        r = c.get("/ready")
        return r.json() if r.status_code == status else None

    up = wait_for(lambda: ready_is(200), 30, "every service to be ready")
    assert up == {"ready": True, "services": {"spec_store": True, "planner": True, "learner": True}}
    learner.popen.kill()
    learner.popen.wait(timeout=10)
    down = wait_for(lambda: ready_is(503), 30, "the killed learner to be seen gone")
    assert down["services"] == {"spec_store": True, "planner": True, "learner": False}
