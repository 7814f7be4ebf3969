"""The HTTP pieces of running a site from the terminal: points of interest on a map, the weight
changes of a diff, and the page's own URLs (deep links serve the page, static files stay)."""

from __future__ import annotations

import httpx

from shared.contracts import ops
from shared.contracts import store as st
from shared.rules.constraints import constraints_of
from shared.rules.geojson import spec_from_geojson
from tests.integration.conftest import Fleet, store_site
from tests.integration.test_gateway import MANAGER, OPERATOR, VIEWER, ok


def test_points_of_interest_diff_weights_and_deep_links(fleet: Fleet) -> None:
    fleet.spec_store()
    url = fleet.gateway()
    c = httpx.Client(base_url=url, timeout=60)
    h, site = store_site(fleet, "poi")
    # points of interest: replaced whole, hash unchanged, validated, map.write only
    pois = [{"name": "bay-1", "x": 3.0, "y": 4.5}, {"name": "bay-2", "x": 10.0, "y": 8.0, "kind": "dock"}]
    m = ok(c.put(f"/maps/{h}/points-of-interest", json={"points_of_interest": pois}, headers=MANAGER))
    assert m["map_hash"] == h and [p["name"] for p in m["points_of_interest"]] == ["bay-1", "bay-2"]
    assert ok(c.get(f"/maps/{h}", headers=VIEWER))["points_of_interest"][1] == {**pois[1]}
    twice = [pois[0], {**pois[1], "name": "bay-1"}]
    r = c.put(f"/maps/{h}/points-of-interest", json={"points_of_interest": twice}, headers=MANAGER)
    assert r.status_code == 422 and r.json()["error"]["field"] == "pois[1].name"
    off = [{"name": "far", "x": 1e4, "y": 0.0}]
    r = c.put(f"/maps/{h}/points-of-interest", json={"points_of_interest": off}, headers=MANAGER)
    assert r.status_code == 422 and r.json()["error"]["field"] == "pois[0]"
    r = c.put(f"/maps/{h}/points-of-interest", json={"points_of_interest": pois}, headers=OPERATOR)
    assert r.status_code == 403
    r = c.put(f"/maps/{'0' * 64}/points-of-interest", json={"points_of_interest": pois}, headers=MANAGER)
    assert r.status_code == 404
    assert len(ok(c.get(f"/maps/{h}", headers=VIEWER))["points_of_interest"]) == 2  # refusals stored nothing

    # a diff names the learned weights that changed, constraint by constraint
    v1 = fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="poi"))
    n = len(constraints_of(spec_from_geojson(v1.geojson)))
    learned = [float(k) for k in range(n)]
    fleet.call()(
        ops.SPEC_UPDATE,
        st.SpecUpdate(spec_id="poi", base_version=1, geojson=v1.geojson, author="t", message="m", weights=learned),
    )
    d = ok(c.get("/specs/poi/diff", params={"a": 1, "b": 2}, headers=VIEWER))
    assert d["added"] == d["removed"] == d["changed"] == []
    assert len(d["weights"]) == n and d["weights"][1]["old"] is None and d["weights"][1]["new"] == 1.0
    first = constraints_of(spec_from_geojson(v1.geojson))[0]
    assert d["weights"][0]["constraint"] == first.label and d["weights"][0]["rule_id"] == first.rule_id
    assert ok(c.get("/specs/poi/diff", params={"a": 2, "b": 2}, headers=VIEWER))["weights"] == []

    # the page's URLs serve the page; its files are still files; the API is not shadowed
    for path in ("/ui/", "/ui/specs/poi/v/2", "/ui/sessions/abc", "/ui/sessions", "/ui/robots", "/ui/sites/new"):
        r = c.get(path)
        assert r.status_code == 200 and "prefleet operator terminal" in r.text, path
    assert c.get("/ui/app.js").headers["content-type"].startswith(("text/javascript", "application/javascript"))
    assert c.get("/ui/nothing-here.js").status_code == 404
    assert c.get("/specs/poi", headers=VIEWER).json()["version"] == 2
    assert site.grid.points_of_interest  # the bundled warehouse has its own, replaced above
