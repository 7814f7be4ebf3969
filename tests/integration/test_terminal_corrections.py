"""Corrections in a real browser (thesis 10.2): an operator drags a via-point off a shown path, sees the
path snapped to the lattice with its duration and the rules it breaks, sends it by Enter; a fleet
manager watching the session gets the next query by server push, sees the rule proposed from the
correction on the map and accepts it, and the specification gets a new version with that rule.

The set-up is the HTTP test's (tests/integration/test_unified_sessions.py): a generated warehouse
whose specification has one rule, and an operator who avoids an area no rule covers.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from tests.integration.terminal_support import (
    Pages,
    Terminal,
    accessible,
    auth,
    chromium,
    drag_world,
    needs_browser,
    shot,
    terminal_fleet,
)

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser
TASK = {"from": "dock-1", "to": "rack-1b"}


@pytest.fixture(scope="module")
def terminal(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Terminal]:
    yield from terminal_fleet(tmp_path_factory.mktemp("terminal-corrections"))


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    yield from chromium(playwright_api)


@pytest.fixture
def page_for(browser: Any, terminal: Terminal) -> Iterator[Pages]:
    pages = Pages(browser, terminal)
    yield pages
    pages.close()


def ok(r: Any, status: int = 200) -> Any:
    assert r.status_code == status, r.text
    return r.json()


def crosses(zone: Any, poses: Any) -> bool:
    return bool(shapely.intersects_xy(zone, *np.asarray(poses)[:, :2].T).any())


def xy(poses: list[list[float]]) -> np.ndarray[Any, Any]:
    return np.asarray(poses, dtype=float)[:, :2]


def test_a_dragged_correction_is_previewed_sent_and_its_proposed_rule_accepted(
    terminal: Terminal, page_for: Pages
) -> None:
    c, fm, op = terminal.http, auth("fleet-manager"), auth("operator")
    m = ok(c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=fm))
    junction = [f for f in m["sample_spec"]["features"] if f["id"] == "junction-1"]
    geo = {"type": "FeatureCollection", "features": junction}
    ok(c.post("/specs", json={"spec_id": "proposed", "map_hash": m["map_hash"], "geojson": geo}, headers=fm), 201)
    [fastest] = ok(c.post("/plan", json={"spec_id": "proposed", "tasks": [TASK]}, headers=op))["paths"]
    mid = xy(fastest["poses"])[len(fastest["poses"]) * 3 // 4]
    zone = box(*(mid - 1.2), *(mid + 1.2))  # where the operator will not let robots drive; no rule says so
    in_mind = {"type": "Feature", "id": "zone", "geometry": shapely.geometry.mapping(zone), "properties": {"kind": "avoid_zone"}}
    hidden = {"type": "FeatureCollection", "features": [*junction, in_mind]}
    ok(c.post("/specs", json={"spec_id": "in-mind", "map_hash": m["map_hash"], "geojson": hidden}, headers=fm), 201)
    [around] = ok(c.post("/plan", json={"spec_id": "in-mind", "tasks": [TASK]}, headers=op))["paths"]
    start = {"spec_id": "proposed", "strategy": "deterministic", "tasks": [TASK], "budget": 6}
    s = ok(c.post("/sessions", json=start, headers=op), 201)
    sid, q = s["session_id"], s["pending"]
    shown = xy(q["a"]["poses"])
    assert crosses(zone, shown)
    # the via-point: the position of the operator's own path farthest from the shown path A
    gap = [float(np.min(np.linalg.norm(shown - p, axis=1))) for p in xy(around["poses"])]
    target = tuple(xy(around["poses"])[int(np.argmax(gap))])
    grab = tuple(shown[int(np.argmin(np.linalg.norm(shown - np.array(target), axis=1)))])

    page = page_for("operator")
    page.wait_for_selector("#session-strategy")
    assert "corrections" in page.eval_on_selector_all("#session-strategy option", "os => os.map(o => o.value)")
    page.evaluate(f"window.prefleet.navigate('/ui/sessions/{sid}')")
    page.wait_for_selector("#path-a")
    manager = page_for("fleet-manager", path=f"/ui/sessions/{sid}")
    manager.wait_for_selector("#path-a")

    page.locator("body").press("c")  # the key starts correcting, Esc cancels
    page.wait_for_selector("#correcting")
    page.locator("#map").press("Escape")
    page.wait_for_selector("#correct")
    assert page.evaluate("window.prefleet.views.sessions.fix") is None
    page.locator("body").press("c")
    page.wait_for_selector("#correcting")
    accessible(page, "correcting a path")

    drag_world(page, grab, target)  # drag the path off the area
    page.wait_for_selector("#fix-preview")
    fix = page.evaluate("window.prefleet.views.sessions.fix.preview")
    [[vx, vy]] = page.evaluate("window.prefleet.views.sessions.fix.via")
    assert (vx, vy) == pytest.approx(target, abs=0.05)  # where it was dropped
    assert not crosses(zone, fix["path"]["poses"])  # the snapped path goes around
    layer = page.evaluate("window.prefleet.map.layers.paths.find(p => p.label === 'correction').points")
    assert layer == [p[:2] for p in fix["path"]["poses"]]  # the preview is what the map shows
    assert page.text_content("#fix-duration").startswith(f"{fix['path']['travel_time']:.1f} s")
    assert page.get_attribute("#fix-explained", "data-explained") == "no"  # only time: no rule explains it
    assert ok(c.get(f"/sessions/{sid}", headers=op))["iteration"] == 0  # previewed, nothing sent
    shot(page, "correction-preview.png")

    page.locator("#map").press("Enter")  # sends the previewed path
    page.wait_for_function("window.prefleet.views.sessions.status.iteration === 1")
    s = ok(c.get(f"/sessions/{sid}", headers=op))
    assert s["corrections"] == [q["iteration"]] and s["best"][0]["poses"] == fix["path"]["poses"]
    [proposal] = s["proposals"]
    # the fleet manager's page follows by push: the next query and the proposed rule on the map
    manager.wait_for_function(
        f"window.prefleet.views.sessions.status?.pending?.iteration === {s['pending']['iteration']}", timeout=60_000
    )
    manager.wait_for_selector(f"[data-proposal='{proposal['proposal_id']}'] .proposal-accept")
    ghosts = manager.evaluate("window.prefleet.map.layers.ghosts.map(g => g.ring)")
    assert ghosts == [proposal["rule"]["geometry"]["coordinates"][0]]
    assert page.locator(".proposal-accept").count() == 0  # an operator sees it but does not decide
    accessible(manager, "a proposed rule")
    shot(manager, "proposed-rule.png")

    manager.click(f"[data-proposal='{proposal['proposal_id']}'] .proposal-accept")
    manager.wait_for_function("window.prefleet.views.sessions.status.spec_version === 2")
    assert manager.locator("#proposals").count() == 0  # decided
    v2 = ok(c.get("/specs/proposed/versions/2", headers=op))
    assert v2["author"] == "dev-fleet-manager" and v2["geojson"]["features"][-1]["id"] == proposal["rule"]["id"]
    s = ok(c.get(f"/sessions/{sid}", headers=op))
    assert s["spec_version"] == 2 and s["proposals"][0]["status"] == "accepted"
    page.wait_for_function("window.prefleet.views.sessions.status.spec_version === 2")  # the operator's too
