"""Choices, corrections and modifications over HTTP (thesis 10.2), and the corrections strategy (chapter 9).

One fleet (real router, spec_store on SQLite, two planner workers, the learner, the gateway),
answered by simulated operators through the HTTP API only:

* a deterministic session on part of the generated warehouse's rules: the operator (hidden
  weights per rule) chooses, corrects the first query where neither path is its optimum (its
  optimum's positions as via-points, previewed, then sent as previewed), and after that the
  session continues under a version with one more rule, written through the session's
  modification endpoint; the session ends with weights under which its correction is optimal;
* a corrections session on a specification without rules: the operator avoids an area the
  fastest path crosses, corrects every path entering it and finds the others fine; the
  accepted specification sends an assigned robot around the area.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import shapely
from shapely.geometry import box

from services.gateway.config import DEVELOPMENT_TOKENS
from tests.integration.conftest import open_fleet
from tests.integration.test_learner import Robots

H = {role: {"Authorization": f"Bearer {t}"} for role, t in DEVELOPMENT_TOKENS.items()}
V1_RULES = ("junction-1", "aisle-1", "dock-apron")
ADDED_RULE = "dock-reserved"
TASKS = [{"from": "dock-1", "to": "rack-1b"}, {"from": "dock-4", "to": "rack-2a"}]


@pytest.fixture(scope="module")
def gateway(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[httpx.Client, dict[str, Any], Robots]]:
    tmp: Path = tmp_path_factory.mktemp("unified")
    with open_fleet(tmp) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
        fleet.planner("w2")
        fleet.learner()
        robots = Robots(fleet.session)
        c = httpx.Client(base_url=fleet.gateway(), timeout=180)
        m = c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=H["fleet-manager"])
        assert m.status_code == 200, m.text
        yield c, m.json(), robots


def ok(r: httpx.Response, status: int = 200) -> Any:
    assert r.status_code == status, r.text
    return r.json()


def cost(path: dict[str, Any], w: np.ndarray[Any, Any]) -> float:
    return float(path["travel_time"] + np.dot(path["phi"], w))


def rules(m: dict[str, Any], ids: tuple[str, ...]) -> dict[str, Any]:
    geo = m["sample_spec"]
    return {**geo, "features": [f for f in geo["features"] if f["id"] in ids]}


def test_choices_a_correction_and_a_modification_end_with_weights_that_make_the_correction_optimal(
    gateway: tuple[httpx.Client, dict[str, Any], Robots],
) -> None:
    c, m, robots = gateway
    body = {"spec_id": "mixed", "map_hash": m["map_hash"], "geojson": rules(m, V1_RULES)}
    ok(c.post("/specs", json=body, headers=H["fleet-manager"]), 201)
    start = {"spec_id": "mixed", "strategy": "deterministic", "tasks": TASKS, "budget": 30, "seed": 3}
    robots_of = {"dock-1->rack-1b": ["robot-1"]}  # naming robots takes fleet.assign: a fleet manager starts it
    s = ok(c.post("/sessions", json={**start, "robots": robots_of}, headers=H["fleet-manager"]), 201)
    sid = s["session_id"]
    rng = np.random.default_rng(11)
    minds: dict[str, float] = {}  # the operator's seconds per unit of each constraint, by label

    def weights(view: dict[str, Any]) -> np.ndarray[Any, Any]:
        for k in view["constraints"]:
            minds.setdefault(k["label"], float(rng.uniform(1, 10)) if k["sign"] > 0 else 0.0)
        return np.array([minds[k["label"]] for k in view["constraints"]])

    fixed: dict[str, Any] | None = None
    modified = False
    while s["pending"] is not None:
        q, w = s["pending"], weights(s)
        plan = {
            "spec_id": "mixed",
            "version": s["spec_version"],
            "tasks": [TASKS[q["task_index"]]],
            "weights": w.tolist(),
        }
        [best] = ok(c.post("/plan", json=plan, headers=H["operator"]))["paths"]
        if fixed is None and cost(best, w) < min(cost(q["a"], w), cost(q["b"], w)) - 1e-6:
            via = best["poses"][1:-1:2]  # every other position of its optimum, clicked on the map
            preview = {"iteration": q["iteration"], "correction": {"via": [p[:2] for p in via]}}
            p = ok(c.post(f"/sessions/{sid}/corrections/preview", json=preview, headers=H["operator"]))
            assert cost(p["path"], w) == pytest.approx(cost(best, w)) and p["explained"]
            assert ok(c.get(f"/sessions/{sid}", headers=H["viewer"]))["iteration"] == s["iteration"]  # nothing sent
            fix = {"iteration": q["iteration"], "correction": {"edges": p["edges"]}}
            s = ok(c.post(f"/sessions/{sid}/answers", json=fix, headers=H["operator"]))
            fixed = {"task": q["task_index"], "iteration": q["iteration"], "travel_time": p["path"]["travel_time"]}
            if q["task_index"] == 0:
                assert "corrected" in robots.next("robot-1", where=lambda r: "corrected" in r.reason).reason
            continue
        choice = "a" if cost(q["a"], w) <= cost(q["b"], w) else "b"
        s = ok(
            c.post(
                f"/sessions/{sid}/answers", json={"iteration": q["iteration"], "choice": choice}, headers=H["operator"]
            )
        )
        if fixed is not None and not modified:  # one more choice after the correction, then a new rule
            answered = s["iteration"]
            edit = {"base_version": 1, "geojson": rules(m, (*V1_RULES, ADDED_RULE)), "message": "reserve dock 3"}
            for role in ("viewer", "operator"):  # writing the version takes spec.write
                denied = c.post(f"/sessions/{sid}/modifications", json=edit, headers=H[role])
                assert denied.status_code == 403, (role, denied.text)
            s = ok(c.post(f"/sessions/{sid}/modifications", json=edit, headers=H["fleet-manager"]))
            assert s["spec_version"] == 2 and s["versions"] == [1, 2] and s["iteration"] == answered
            assert s["corrections"] == [fixed["iteration"]] and len(s["constraints"]) > len(minds)
            assert all(len(b["phi"]) == len(s["constraints"]) for b in s["best"])  # re-evaluated under version 2
            modified = True
    assert fixed is not None and modified and s["done"]
    # the weights accepting writes make the correction optimal: planning its task under them finds no cheaper path
    est = np.array(ok(c.get(f"/sessions/{sid}/revised-spec", headers=H["viewer"]))["weights"])
    corrected = s["best"][fixed["task"]]
    assert corrected["travel_time"] == pytest.approx(fixed["travel_time"])  # still the task's best path
    plan = {"spec_id": "mixed", "version": 2, "tasks": [TASKS[fixed["task"]]], "weights": est.tolist()}
    [under_est] = ok(c.post("/plan", json=plan, headers=H["operator"]))["paths"]
    assert cost(corrected, est) == pytest.approx(cost(under_est, est), rel=1e-6, abs=1e-6)
    accepted = ok(c.post(f"/sessions/{sid}/accept", headers=H["fleet-manager"]), 201)
    written = [r if w is None else w for w, r in zip(accepted["weights"], est.tolist(), strict=True)]
    assert accepted["version"] == 3 and accepted["parent"] == 2 and written == pytest.approx(est.tolist())


def crosses(zone: Any, poses: list[list[float]] | np.ndarray[Any, Any]) -> bool:
    return bool(shapely.intersects_xy(zone, *np.asarray(poses)[:, :2].T).any())


def test_a_corrections_session_over_http_sends_robots_around_what_the_operator_avoids(
    gateway: tuple[httpx.Client, dict[str, Any], Robots],
) -> None:
    c, m, robots = gateway
    fm, op = H["fleet-manager"], H["operator"]

    def spec(spec_id: str, features: list[dict[str, Any]]) -> None:
        geo = {"type": "FeatureCollection", "features": features}
        ok(c.post("/specs", json={"spec_id": spec_id, "map_hash": m["map_hash"], "geojson": geo}, headers=fm), 201)

    spec("open", [])
    task = TASKS[0]
    [fastest] = ok(c.post("/plan", json={"spec_id": "open", "tasks": [task]}, headers=op))["paths"]
    mid = np.array(fastest["poses"][len(fastest["poses"]) // 2][:2])
    zone = box(*(mid - 1.2), *(mid + 1.2))  # the operator keeps robots out of this area; no rule says so
    geometry = shapely.geometry.mapping(zone)
    spec("hidden", [{"type": "Feature", "id": "zone", "geometry": geometry, "properties": {"kind": "avoid_zone"}}])
    [around] = ok(c.post("/plan", json={"spec_id": "hidden", "tasks": [task]}, headers=op))["paths"]
    assert not crosses(zone, around["poses"])

    assign = {"assignments": [{"robot_id": "robot-2", "spec_id": "open", "task": task}]}
    assert ok(c.put("/fleet/assignments", json=assign, headers=fm))["robots_updated"] == 1
    v1 = robots.next("robot-2", where=lambda r: r.spec_id == "open" and r.spec_version == 1)
    assert crosses(zone, v1.poses)  # the fastest path crosses the area

    start = {"spec_id": "open", "strategy": "corrections", "tasks": [task], "budget": 8, "seed": 1, "cell_m": 1.0}
    s = ok(c.post("/sessions", json=start, headers=op), 201)
    sid = s["session_id"]
    assert s["strategy"] == "corrections" and s["cost_map"] is not None and s["estimate"] == []
    corrections = 0
    while s["pending"] is not None:
        q = s["pending"]
        assert q["kind"] == "single" and q["b"] is None
        if crosses(zone, q["a"]["poses"]):  # it clicks its way around the area
            fix = {"via": [p[:2] for p in around["poses"][1:-1]]}
            p = ok(
                c.post(
                    f"/sessions/{sid}/corrections/preview",
                    json={"iteration": q["iteration"], "correction": fix},
                    headers=op,
                )
            )
            assert not crosses(zone, p["path"]["poses"])
            answer: dict[str, Any] = {"iteration": q["iteration"], "correction": {"edges": p["edges"]}}
            corrections += 1
        else:
            answer = {"iteration": q["iteration"], "choice": "fine"}
        s = ok(c.post(f"/sessions/{sid}/answers", json=answer, headers=op))
    assert corrections >= 1 and s["done"]
    assert max(s["cost_map"]["w"]) > 1.0  # the area costs more than the prior
    assert ok(c.get(f"/sessions/{sid}/report", headers=H["viewer"]))["tasks"][0]["changed"]
    revised = ok(c.get(f"/sessions/{sid}/revised-spec", headers=H["viewer"]))
    assert revised["rules"] and {r["status"] for r in revised["rules"]} == {"made soft"}  # the learned areas
    v2 = ok(c.post(f"/sessions/{sid}/accept", headers=fm), 201)
    assert v2["version"] == 2 and v2["lattice"]["features"] == "length" and v2["weights"]
    assert len(v2["geojson"]["features"]) == len(v2["weights"]) and v2["weights"] == pytest.approx(revised["weights"])
    moved = robots.next("robot-2", where=lambda r: r.spec_id == "open" and r.spec_version == 2)
    assert not crosses(zone, moved.poses)  # the robot now drives around it


def test_a_correction_the_rules_cannot_explain_proposes_a_rule_the_fleet_manager_accepts(
    gateway: tuple[httpx.Client, dict[str, Any], Robots],
) -> None:
    c, m, _ = gateway
    fm, op = H["fleet-manager"], H["operator"]
    body = {"spec_id": "proposed", "map_hash": m["map_hash"], "geojson": rules(m, ("junction-1",))}
    ok(c.post("/specs", json=body, headers=fm), 201)
    task = TASKS[0]
    [fastest] = ok(c.post("/plan", json={"spec_id": "proposed", "tasks": [task]}, headers=op))["paths"]
    mid = np.array(fastest["poses"][len(fastest["poses"]) * 3 // 4][:2])
    zone = box(*(mid - 1.2), *(mid + 1.2))  # off the junction: no rule of the spec says anything here
    s = ok(c.post("/sessions", json={"spec_id": "proposed", "tasks": [task], "budget": 6}, headers=op), 201)
    sid, q = s["session_id"], s["pending"]
    assert crosses(zone, q["a"]["poses"])
    geometry = shapely.geometry.mapping(zone)
    hidden = {
        "type": "FeatureCollection",
        "features": [
            *rules(m, ("junction-1",))["features"],
            {"type": "Feature", "id": "zone", "geometry": geometry, "properties": {"kind": "avoid_zone"}},
        ],
    }
    ok(c.post("/specs", json={"spec_id": "in-mind", "map_hash": m["map_hash"], "geojson": hidden}, headers=fm), 201)
    [around] = ok(c.post("/plan", json={"spec_id": "in-mind", "tasks": [task]}, headers=op))["paths"]
    fix = {"iteration": q["iteration"], "correction": {"via": [p[:2] for p in around["poses"][1:-1]]}}
    p = ok(c.post(f"/sessions/{sid}/corrections/preview", json=fix, headers=op))
    assert not crosses(zone, p["path"]["poses"]) and p["path"]["violations"] == q["a"]["violations"]
    assert not p["explained"]  # as the rules see it, the detour only costs time
    s = ok(
        c.post(
            f"/sessions/{sid}/answers", json={"iteration": q["iteration"], "correction": fix["correction"]}, headers=op
        )
    )
    [proposal] = s["proposals"]
    assert proposal["status"] == "open" and proposal["rule"]["properties"]["kind"] == "avoid_zone"
    assert shapely.geometry.shape(proposal["rule"]["geometry"]).intersects(zone)
    url = f"/sessions/{sid}/proposals/{proposal['proposal_id']}"
    assert c.post(url, json={"decision": "accept"}, headers=op).status_code == 403  # fleet managers decide
    s = ok(c.post(url, json={"decision": "accept"}, headers=fm))
    assert s["spec_version"] == 2 and s["versions"] == [1, 2] and s["proposals"][0]["status"] == "accepted"
    v2 = ok(c.get("/specs/proposed/versions/2", headers=H["viewer"]))
    assert v2["author"].startswith("dev-fleet-manager via gateway")  # the human, then the services that wrote it
    assert v2["geojson"]["features"][-1]["id"] == proposal["rule"]["id"]
    assert s["corrections"] == [q["iteration"]] and s["iteration"] == 1  # the correction was kept
