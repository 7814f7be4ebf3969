"""Driving styles in the fleet over HTTP: store a robot type's style, plan on its learned and full sets."""

from __future__ import annotations

from typing import Any

import httpx

from tests.integration.conftest import Fleet
from tests.integration.test_gateway import MANAGER, OPERATOR, VIEWER, ok
from tests.style_example import small_style


def test_a_robot_type_plans_on_its_learned_control_set(fleet: Fleet) -> None:
    style = small_style().to_dict()
    fleet.spec_store()
    fleet.planner("w1")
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
    assert stale.status_code == 409
    [listed] = ok(c.get("/robot-types", headers=VIEWER))
    assert listed["robot_type"] == "tugger" and listed["style"] is None
    assert ok(c.get("/robot-types/tugger/style", headers=VIEWER))["style"] == style
    assert c.get("/robot-types/forklift/style", headers=VIEWER).status_code == 404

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
