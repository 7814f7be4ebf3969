"""Driving styles in the fleet over HTTP: store a robot type's style, plan on its learned and full sets."""

from __future__ import annotations

import json
from typing import Any

import httpx
import numpy as np
import pytest

from services.bus.rpc import call_raw
from shared import keys
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts import store as st
from shared.contracts.base import encode
from shared.contracts.common import GridMsg
from tests.integration.conftest import SITE, Fleet
from tests.integration.test_gateway import MANAGER, OPERATOR, VIEWER, ok
from tests.shared.control_sets.conftest import FAMILY, SMALL
from tests.style_example import FLOOR, demonstration_csvs, small_style


def test_a_robot_type_plans_on_its_learned_control_set(fleet: Fleet) -> None:
    style = small_style().to_dict()
    fleet.spec_store()
    fleet.planner("w1")
    fleet.learner()
    c = httpx.Client(base_url=fleet.gateway(), timeout=120)
    m = ok(c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=MANAGER))
    body = {"spec_id": "wh", "map_hash": m["map_hash"], "geojson": m["sample_spec"]}
    ok(c.post("/specs", json=body, headers=MANAGER), 201)
    # only a fleet manager (or admin) stores styles; a bad field is named
    assert c.put("/robot-types/tugger/style", json={"style": style}, headers=OPERATOR).status_code == 403
    bad = c.put("/robot-types/tugger/style", json={"style": {**style, "k": 0}}, headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "style.k", bad.text
    rows = [list(r) for r in style["connections"]]
    rows[0][6] = 99  # no such family member
    bad = c.put("/robot-types/tugger/style", json={"style": {**style, "connections": rows}}, headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"].startswith("style.connections[0]"), bad.text
    assert c.put("/robot-types/no way/style", json={"style": style}, headers=MANAGER).status_code == 422
    v1 = ok(c.put("/robot-types/tugger/style", json={"style": style, "message": "from 2 drives"}, headers=MANAGER))
    assert (v1["version"], v1["k"], v1["connections"], v1["demonstrations"]) == (1, 8, len(rows), 2)
    assert v1["author"] == "dev-fleet-manager via gateway" and v1["weights"] == style["weights"]
    stale = c.put("/robot-types/tugger/style", json={"style": style, "base_version": 2}, headers=MANAGER)
    assert stale.status_code == 409 and stale.json()["error"]["field"] == "base_version", stale.text
    [listed] = ok(c.get("/robot-types", headers=VIEWER))
    assert listed["robot_type"] == "tugger" and listed["style"] is None
    assert ok(c.get("/robot-types/tugger/style", headers=VIEWER))["style"] == style
    assert c.get("/robot-types/forklift/style", headers=VIEWER).status_code == 404
    # the control set's connections, drawn: every row of the stored set, from its start to its end
    drawn = ok(c.get("/robot-types/tugger/style/control-set", headers=VIEWER))
    assert (drawn["version"], drawn["k"], drawn["connections"]) == (1, 8, len(rows)) == (1, 8, len(drawn["primitives"]))
    assert drawn["t_error"] == pytest.approx(style["t_error"]) and drawn["gap"] == pytest.approx(style["solver"]["gap"])
    step, speeds = style["neighbourhood"]["step_m"], style["neighbourhood"]["speeds_mps"]
    for prim, (h0, v0, dx, dy, h1, v1_, _) in zip(drawn["primitives"], rows, strict=True):
        assert (prim["start_heading_deg"], prim["start_speed_mps"]) == (45 * h0, speeds[v0])
        assert (prim["end_heading_deg"], prim["end_speed_mps"]) == (45 * h1, speeds[v1_])
        assert prim["points"][0] == [0, 0] and prim["points"][-1] == pytest.approx([dx * step, dy * step], abs=1e-4)
    assert c.get("/robot-types/forklift/style/control-set", headers=VIEWER).status_code == 404
    bad = c.get("/robot-types/no way/style/control-set", headers=VIEWER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "robot_type", bad.text
    assert c.get("/robot-types/tugger/style/control-set").status_code == 401

    pois = [p["name"] for p in m["points_of_interest"]]
    tasks = [{"from": pois[0], "to": pois[5]}, {"from": pois[2], "to": pois[1]}]
    site = ok(c.post("/plan", json={"spec_id": "wh", "tasks": tasks}, headers=OPERATOR))
    learned = ok(c.post("/plan", json={"spec_id": "wh", "tasks": tasks, "robot_type": "tugger"}, headers=OPERATOR))
    assert (learned["robot_type"], learned["style_version"], learned["control_set"]) == ("tugger", 1, "learned")
    labels = [k["label"] for k in site["constraints"]]
    assert [k["label"] for k in learned["constraints"]] == labels  # the same rules, on another lattice
    assert [p["travel_time"] for p in learned["paths"]] != [p["travel_time"] for p in site["paths"]]
    assert (
        c.post("/plan", json={"spec_id": "wh", "tasks": tasks, "robot_type": "crane"}, headers=OPERATOR).status_code
        == 404
    )

    cmp: dict[str, Any] = ok(
        c.post("/plan/compare", json={"spec_id": "wh", "tasks": tasks, "robot_type": "tugger"}, headers=OPERATOR)
    )
    full, mine = cmp["sets"]
    assert (full["control_set"], mine["control_set"], cmp["style_version"]) == ("full", "learned", 1)
    assert mine["states"] == full["states"] and mine["edges"] < full["edges"]  # E is a subset of B
    for a, b, r in zip(full["paths"], mine["paths"], cmp["time_ratio"], strict=True):
        assert b["cost"] >= a["cost"] - 1e-6  # the learned lattice is a subgraph: never cheaper
        assert r == b["travel_time"] / a["travel_time"]
    assert [p["travel_time"] for p in mine["paths"]] == [p["travel_time"] for p in learned["paths"]]
    assert mine["total_travel_time"] == sum(p["travel_time"] for p in mine["paths"])
    assert cmp["t_error"] == style["t_error"]
    assert c.post("/plan/compare", json={"spec_id": "wh", "tasks": tasks}, headers=OPERATOR).status_code == 422
    assert c.post("/plan/compare", json={**body, "robot_type": "tugger"}, headers=VIEWER).status_code == 403

    # rule weights are learned on the robot type's lattice as on any other (thesis chapters 4-5)
    create = {"spec_id": "wh", "tasks": tasks, "budget": 6, "seed": 2, "robot_type": "tugger"}
    view = ok(c.post("/sessions", json=create, headers=OPERATOR), 201)
    assert (view["params"]["robot_type"], view["params"]["style_version"]) == ("tugger", 1)
    assert [k["label"] for k in view["constraints"]] == labels
    first = ok(c.post("/plan", json={"spec_id": "wh", "tasks": tasks, "robot_type": "tugger"}, headers=OPERATOR))
    assert [b["travel_time"] for b in view["best"]] == [p["travel_time"] for p in first["paths"]]
    signs = np.array([k["sign"] for k in view["constraints"]])
    lo = np.array([k["lower"] for k in view["constraints"]])
    rng = np.random.default_rng(4)
    w_user = np.where(signs > 0, rng.uniform(0, 15, signs.size), rng.uniform(0.5, 1.0, signs.size) * lo)
    while not view["done"] and view["pending"] is not None:
        q = view["pending"]
        ca, cb = (p["travel_time"] + np.dot(p["phi"], w_user) for p in (q["a"], q["b"]))
        choice = "same" if abs(ca - cb) < 1e-9 else ("a" if ca < cb else "b")
        answer = {"iteration": q["iteration"], "choice": choice}
        view = ok(c.post(f"/sessions/{view['session_id']}/answers", json=answer, headers=OPERATOR))
    revised = ok(c.get(f"/sessions/{view['session_id']}/revised-spec", headers=VIEWER))
    for rule, w in zip(revised["constraints"], w_user, strict=True):
        lo_i, hi_i = rule["interval"]
        assert lo_i - 1e-6 <= w <= hi_i + 1e-6, rule  # the answers never cut off the operator's own weights
    bad = {**create, "robot_type": "crane"}
    assert c.post("/sessions", json=bad, headers=OPERATOR).status_code == 404

    # a robot assigned with its type drives on the type's learned lattice, the other on the site's
    assign = [
        {"robot_id": "robot-1", "spec_id": "wh", "task": tasks[0], "robot_type": "tugger"},
        {"robot_id": "robot-2", "spec_id": "wh", "task": tasks[0]},
    ]
    done = ok(c.put("/fleet/assignments", json={"assignments": assign}, headers=MANAGER))
    assert done["robots_updated"] == 2 and done["assignments"][0]["style"]["robot_type"] == "tugger"
    robots = {r["robot_id"]: r for r in ok(c.get("/fleet/robots", headers=VIEWER))["robots"]}
    assert robots["robot-1"]["duration_s"] == pytest.approx(learned["paths"][0]["travel_time"], rel=1e-9)
    assert robots["robot-2"]["duration_s"] == pytest.approx(site["paths"][0]["travel_time"], rel=1e-9)
    # and the fleet view says which style each drives (nothing did, before)
    assert robots["robot-1"]["style"] == {"robot_type": "tugger", "version": 1, "control_set": "learned"}
    assert robots["robot-2"]["style"] is None
    # the document as GET shows it can be sent back as it is: robot-1 keeps the style version it has
    shown = ok(c.get("/fleet/assignments", headers=VIEWER))["assignments"]
    assert shown[0]["style"] == {"robot_type": "tugger", "version": 1, "control_set": "learned"}
    again = ok(c.put("/fleet/assignments", json={"assignments": shown}, headers=MANAGER))  # 422 before: no field style
    assert again["assignments"] == shown
    both = [{**shown[0], "robot_type": "tugger"}]
    r = c.put("/fleet/assignments", json={"assignments": both}, headers=MANAGER)
    assert r.status_code == 422 and r.json()["error"]["field"] == "assignments[0].style", r.text
    gone = [{**shown[0], "style": {**shown[0]["style"], "version": 9}}]
    r = c.put("/fleet/assignments", json={"assignments": gone}, headers=MANAGER)
    assert r.status_code == 404 and r.json()["error"]["field"] == "assignments[0].style", r.text
    assert ok(c.get("/fleet/assignments", headers=VIEWER))["assignments"] == shown  # nothing stored by either
    unknown = [assign[1], {**assign[0], "robot_type": "crane"}]
    r = c.put("/fleet/assignments", json={"assignments": unknown}, headers=MANAGER)
    assert r.status_code == 404 and r.json()["error"]["field"] == "assignments[1].robot_type", r.text
    r = c.put(
        "/fleet/assignments", json={"assignments": [assign[1], {**assign[1], "spec_id": "no-such"}]}, headers=MANAGER
    )
    assert r.status_code == 404 and r.json()["error"]["field"] == "assignments[1].spec_id", r.text


def test_a_style_is_learned_from_uploaded_demonstrations(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    gateway = fleet.gateway()
    c = httpx.Client(base_url=gateway, timeout=120)
    floor = fleet.call()(ops.MAP_PUT, st.MapPut(map=GridMsg.of(FLOOR))).map_hash
    csvs = demonstration_csvs()
    form = {
        "map_hash": floor,
        "k": "8",
        "samples": "8",
        "neighbourhood": json.dumps(SMALL.to_dict()),
        "family": json.dumps(FAMILY.to_dict()),
    }
    files = [("demonstrations", (f"drive-{i}.csv", text.encode(), "text/csv")) for i, text in enumerate(csvs)]
    url = "/robot-types/tugger/style/demonstrations"
    broken = [("demonstrations", ("bad.csv", b"t,x,y,heading,speed\n0,1,2,x,1\n", "text/csv"))]
    bad = c.post(url, data=form, files=broken, headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "bad.csv:line 2", bad.text
    one_pose = [("demonstrations", ("short.csv", b"t,x,y,heading,speed\n0,1,2,0,1\n", "text/csv"))]
    bad = c.post(url, data=form, files=one_pose, headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "short.csv:file", bad.text  # at once, by name
    jump = [("demonstrations", ("jump.csv", b"t,x,y,heading,speed\n0,1,2,0,1\n1,2,2,0,1\n2,9,2,0,1\n", "text/csv"))]
    bad = c.post(url, data=form, files=[files[0], *jump], headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "jump.csv:line 4", bad.text  # 7 m in 1 s
    # the worker's own finding names the file too: this drive ends within one step of its start
    still = [("demonstrations", ("still.csv", b"t,x,y,heading,speed\n0,1,2,0,0.5\n1,1.5,2,0,0.5\n", "text/csv"))]
    bad = c.post(url, data=form, files=still, headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "still.csv:goal", bad.text
    bad = c.post(url, data={**form, "family": "[1]"}, files=files, headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "family", bad.text
    assert c.post(url, data=form, files=files, headers=OPERATOR).status_code == 403
    assert ok(c.get("/robot-types", headers=VIEWER)) == []  # nothing was stored
    v1 = ok(c.post(url, data=form, files=files, headers=MANAGER))
    assert (v1["version"], v1["name"], v1["k"], v1["demonstrations"]) == (1, "tugger", 8, 2)
    assert v1["message"] == "learned from 2 demonstrations" and 0 < v1["connections"] <= 8 * 4
    assert v1["style"]["neighbourhood"] == SMALL.to_dict()

    # in the background: checked at once, queued, polled; a failure is the synchronous request's error
    bad = c.post(url, params={"background": "true"}, data=form, files=broken, headers=MANAGER)
    assert bad.status_code == 422 and bad.json()["error"]["field"] == "bad.csv:line 2", bad.text
    assert c.post(url, params={"background": "true"}, data=form, files=files, headers=OPERATOR).status_code == 403
    nowhere = c.post(
        url, params={"background": "true"}, data={**form, "map_hash": "a" * 64}, files=files, headers=MANAGER
    )
    assert nowhere.status_code == 404 and nowhere.json()["error"]["field"] == "map_hash", nowhere.text  # no job
    queued = c.post(
        url, params={"background": "true"}, data={**form, "base_version": "1"}, files=files, headers=MANAGER
    )
    assert queued.status_code == 202, queued.text
    job = queued.json()
    assert queued.headers["location"] == f"/style-jobs/{job['job_id']}" and job["status"] in ("queued", "running")
    assert (job["robot_type"], job["drives"], job["version"]) == ("tugger", 2, None)
    done = ok(c.get(queued.headers["location"], params={"wait_s": 60}, headers=VIEWER))
    assert (done["status"], done["version"], done["error"]) == ("done", 2, None), done
    assert done["started_at"] >= done["submitted_at"] and done["finished_at"] >= done["started_at"]
    assert ok(c.get("/robot-types/tugger/style", headers=VIEWER))["version"] == 2
    stale = c.post(url, params={"background": "true"}, data={**form, "base_version": "1"}, files=files, headers=MANAGER)
    assert stale.status_code == 409 and "latest style version is 2" in stale.text, stale.text  # refused before learning
    assert stale.json()["error"]["field"] == "base_version"
    short = c.post(url, params={"background": "true"}, data=form, files=still, headers=MANAGER)
    assert short.status_code == 202, short.text  # a drive too short to learn from is found by the worker
    failed = ok(c.get(short.headers["location"], params={"wait_s": 60}, headers=VIEWER))
    assert failed["status"] == "failed" and failed["version"] is None, failed
    assert (failed["error"]["code"], failed["error"]["field"]) == ("format_error", "still.csv:goal")
    assert [j["status"] for j in ok(c.get("/style-jobs", headers=VIEWER))] == ["failed", "done"]
    assert ok(c.get("/robot-types/tugger/style", headers=VIEWER))["version"] == 2  # the failed job stored nothing
    assert c.get("/style-jobs/nope", headers=VIEWER).status_code == 404
    tasks = [{"start": {"x": 0.5, "y": 0.5}, "goal": {"x": 6.5, "y": 7.5}}]
    spec = {"type": "FeatureCollection", "features": []}
    ok(c.post("/specs", json={"spec_id": "floor", "map_hash": floor, "geojson": spec}, headers=MANAGER), 201)
    cmp = ok(
        c.post("/plan/compare", json={"spec_id": "floor", "tasks": tasks, "robot_type": "tugger"}, headers=MANAGER)
    )
    full, mine = cmp["sets"]
    [a], [b] = full["paths"], mine["paths"]  # no rules: the cost is the travel time, E's never shorter than B's
    assert a["cost"] == a["travel_time"] and b["cost"] == b["travel_time"] and b["travel_time"] >= a["travel_time"]

    # a job of minutes (50 drives, 1000 prior samples) whose gateway dies: its worker stops learning for
    # nobody and answers the next request within seconds
    drives = [("demonstrations", (f"d-{i}.csv", csvs[i % 2].encode(), "text/csv")) for i in range(50)]
    long = c.post(url, params={"background": "true"}, data={**form, "samples": "1000"}, files=drives, headers=MANAGER)
    assert long.status_code == 202, long.text
    running = ok(c.get(long.headers["location"], params={"wait_s": 30, "status": "queued"}, headers=VIEWER))
    assert running["status"] == "running", running
    fleet.kill_gateway(gateway)
    probe = pl.StyleLearn(name="probe", map_hash="0" * 64, demonstrations=[np.zeros((2, 5))])
    answer = call_raw(fleet.session, keys.planner(SITE, "w1", ops.LEARN_STYLE.name), encode(probe), timeout=30)
    assert b"not_found" in answer  # the worker (one request at a time) had left the long job
    assert fleet.call()(ops.STYLE_GET, st.StyleGet(robot_type="tugger")).version == 2  # nothing stored after
