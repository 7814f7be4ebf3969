"""Corrections in a real browser (thesis 10.2): an operator drags a via-point off a shown path, sees the
path snapped to the lattice with its duration and the rules it breaks, sends it by Enter; a fleet
manager watching the session gets the next query by server push, sees the rule proposed from the
correction on the map and accepts it, and the specification gets a new version with that rule.

The set-up is the HTTP test's (tests/integration/test_unified_sessions.py): a generated warehouse
whose specification has one rule, and an operator who avoids an area no rule covers.
"""

from __future__ import annotations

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
    drag_world,
    needs_browser,
    screen,
    shot,
)
from tests.integration.test_unified_sessions import crosses, ok

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser
TASK = {"from": "dock-1", "to": "rack-1b"}


def xy(poses: list[list[float]]) -> np.ndarray[Any, Any]:
    return np.asarray(poses, dtype=float)[:, :2]


def avoided_area(terminal: Terminal, spec_id: str) -> dict[str, Any]:
    """A session on a one-rule spec whose first path A crosses an area the operator avoids; the
    via-point is the position of the operator's own path farthest from A, ``grab`` the point of A
    nearest to it."""
    c, fm, op = terminal.http, auth("fleet-manager"), auth("operator")
    m = ok(c.post("/maps/generate", json={"seed": 5, "width_m": 36, "height_m": 24}, headers=fm))
    junction = [f for f in m["sample_spec"]["features"] if f["id"] == "junction-1"]
    geo = {"type": "FeatureCollection", "features": junction}
    ok(c.post("/specs", json={"spec_id": spec_id, "map_hash": m["map_hash"], "geojson": geo}, headers=fm), 201)
    [fastest] = ok(c.post("/plan", json={"spec_id": spec_id, "tasks": [TASK]}, headers=op))["paths"]
    mid = xy(fastest["poses"])[len(fastest["poses"]) * 3 // 4]
    zone = box(*(mid - 1.2), *(mid + 1.2))  # where the operator will not let robots drive; no rule says so
    kind = {"kind": "avoid_zone"}
    in_mind = {"type": "Feature", "id": "zone", "geometry": shapely.geometry.mapping(zone), "properties": kind}
    hidden = {"type": "FeatureCollection", "features": [*junction, in_mind]}
    ok(
        c.post("/specs", json={"spec_id": f"{spec_id}-mind", "map_hash": m["map_hash"], "geojson": hidden}, headers=fm),
        201,
    )
    [around] = ok(c.post("/plan", json={"spec_id": f"{spec_id}-mind", "tasks": [TASK]}, headers=op))["paths"]
    start = {"spec_id": spec_id, "strategy": "deterministic", "tasks": [TASK], "budget": 6}
    s = ok(c.post("/sessions", json=start, headers=op), 201)
    shown = xy(s["pending"]["a"]["poses"])
    assert crosses(zone, shown)
    gap = [float(np.min(np.linalg.norm(shown - p, axis=1))) for p in xy(around["poses"])]
    target = tuple(xy(around["poses"])[int(np.argmax(gap))])
    grab = tuple(shown[int(np.argmin(np.linalg.norm(shown - np.array(target), axis=1)))])
    return {"sid": s["session_id"], "q": s["pending"], "zone": zone, "target": target, "grab": grab}


def test_a_dragged_correction_is_previewed_sent_and_its_proposed_rule_accepted(
    terminal: Terminal, page_for: Pages
) -> None:
    c, op = terminal.http, auth("operator")
    a = avoided_area(terminal, "proposed")
    sid, q, zone, target, grab = a["sid"], a["q"], a["zone"], a["target"], a["grab"]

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
    page.wait_for_function("window.prefleet?.views?.sessions?.status.iteration === 1", timeout=120_000)
    s = ok(c.get(f"/sessions/{sid}", headers=op))
    assert s["corrections"] == [q["iteration"]] and s["best"][0]["poses"] == fix["path"]["poses"]
    [proposal] = s["proposals"]
    # the fleet manager's page follows by push: the next query and the proposed rule on the map
    manager.wait_for_function(
        f"window.prefleet?.views?.sessions?.status?.pending?.iteration === {s['pending']['iteration']}", timeout=60_000
    )
    manager.wait_for_selector(f"[data-proposal='{proposal['proposal_id']}'] .proposal-accept")
    ghosts = manager.evaluate("window.prefleet.map.layers.ghosts.map(g => g.ring)")
    assert ghosts == [proposal["rule"]["geometry"]["coordinates"][0]]
    assert page.locator(".proposal-accept").count() == 0  # an operator sees it but does not decide
    assert "Keys:" not in manager.text_content("#panel")  # a manager does not answer: no answer keys offered
    accessible(manager, "a proposed rule")
    shot(manager, "proposed-rule.png")

    manager.click(f"[data-proposal='{proposal['proposal_id']}'] .proposal-accept")
    manager.wait_for_function("window.prefleet?.views?.sessions?.status.spec_version === 2", timeout=120_000)
    manager.wait_for_selector("#proposals", state="detached")  # decided
    v2 = ok(c.get("/specs/proposed/versions/2", headers=op))
    assert v2["author"].startswith("dev-fleet-manager via gateway")  # the human, then the services that wrote it
    assert v2["geojson"]["features"][-1]["id"] == proposal["rule"]["id"]
    s = ok(c.get(f"/sessions/{sid}", headers=op))
    assert s["spec_version"] == 2 and s["proposals"][0]["status"] == "accepted"
    page.wait_for_function("window.prefleet?.views?.sessions?.status.spec_version === 2")  # the operator's too


def test_a_clicked_correction_and_a_proposed_rule_edited_before_it_is_accepted(
    terminal: Terminal, page_for: Pages
) -> None:
    c, op = terminal.http, auth("operator")
    a = avoided_area(terminal, "edited")
    sid = a["sid"]
    page = page_for("operator", path=f"/ui/sessions/{sid}")
    page.wait_for_selector("#correct")
    page.click("#correct")
    page.wait_for_selector("#correcting")
    sx, sy = screen(page, *a["target"])
    page.mouse.click(sx, sy)  # a click off the path: the path passes there
    page.wait_for_selector("#fix-preview")
    assert page.text_content("#fix-count") == "1 via-point"
    fix = page.evaluate("window.prefleet.views.sessions.fix.preview")
    assert not crosses(a["zone"], fix["path"]["poses"])
    page.click("#send-fix")
    page.wait_for_function("window.prefleet?.views?.sessions?.status.iteration === 1", timeout=120_000)
    page.wait_for_selector("#proposals")  # the operator sees it, a fleet manager decides
    [proposal] = ok(c.get(f"/sessions/{sid}", headers=op))["proposals"]

    manager = page_for("fleet-manager", path=f"/ui/sessions/{sid}")
    manager.click(".proposal-edit-open")
    n = proposal["proposal_id"]
    manager.fill(f"#proposal-{n}-name", "Packing area")
    manager.select_option(f"#proposal-{n}-kind", "speed_limit_zone")
    manager.fill(f"#proposal-{n}-speed", "0.3")
    manager.select_option(f"#proposal-{n}-shape", "box")
    accessible(manager, "editing a proposed rule")
    manager.click(".proposal-save")
    manager.wait_for_function("window.prefleet?.views?.sessions?.status.spec_version === 2", timeout=120_000)
    rule = ok(c.get("/specs/edited/versions/2", headers=op))["geojson"]["features"][-1]
    assert rule["properties"] == {"kind": "speed_limit_zone", "name": "Packing area", "max_speed": 0.3}
    cells = shapely.geometry.shape(proposal["rule"]["geometry"])
    assert shapely.geometry.shape(rule["geometry"]).equals(box(*cells.bounds))  # its bounding rectangle
    assert ok(c.get(f"/sessions/{sid}", headers=op))["proposals"][0]["status"] == "edited"
    # a version written meanwhile in Map & rules: the operator takes the session over to it
    v2 = ok(c.get("/specs/edited/versions/2", headers=op))
    fewer = {**v2["geojson"], "features": v2["geojson"]["features"][:-1]}
    body = {"base_version": 2, "geojson": fewer, "message": "the packing area moved"}
    ok(c.post("/specs/edited/versions", json=body, headers=auth("fleet-manager")), 201)
    # announced by push (it took a reload, before); version 2's announcement could offer version 2
    # for a moment, while the session's own move to it was still being drawn
    page.wait_for_function("document.querySelector('#modify-go')?.textContent === 'Continue under version 3'")
    page.click("#modify-go")
    page.wait_for_function("window.prefleet?.views?.sessions?.status.spec_version === 3", timeout=120_000)
    s = ok(c.get(f"/sessions/{sid}", headers=op))
    assert s["versions"] == [1, 2, 3] and s["corrections"] == [1]  # every answer kept
    page.wait_for_selector("#modify", state="detached")  # nothing newer now


def test_a_corrections_session_from_the_menu_shows_one_path_fine_or_corrected_by_keyboard(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("site")
    site = ok(terminal.http.get("/specs/site", headers=auth("viewer")))
    empty = {"spec_id": "cells", "map_hash": site["map_hash"], "geojson": {"type": "FeatureCollection", "features": []}}
    ok(
        terminal.http.post("/specs", json=empty, headers=auth("fleet-manager")), 201
    )  # the strategy learns without rules
    page = page_for("operator")
    page.select_option("#session-spec", "cells")
    page.wait_for_function("window.prefleet?.views?.sessions?.listed === 'cells'")  # drawn: typing now stays
    page.select_option("#session-strategy", "corrections")
    page.fill("#session-budget", "3")
    page.click("#add-task")
    page.click("#start-session")
    page.wait_for_selector("#fine, #error:not([hidden]), #ended", timeout=120_000)
    assert page.locator("#fine").count(), page.text_content("#panel") + page.text_content("#error")
    assert page.locator("#path-b").count() == 0 and page.locator("#prefer-a").count() == 0  # one path
    assert len(page.evaluate("window.prefleet.map.layers.paths")) == 1
    accessible(page, "a one-path query")
    sid = page.evaluate("window.prefleet.views.sessions.sessionId")
    shown = page.evaluate("window.prefleet.views.sessions.status.pending.a.poses")
    page.locator("body").press("c")
    page.wait_for_selector("#correcting")
    # by keyboard: the arrows move the cursor to a point of interest off the path, Space places a via-point
    pois = {p["name"]: (p["x"], p["y"]) for p in page.evaluate("window.prefleet.map.grid.points_of_interest")}
    goal = pois["charger-2"]
    page.focus("#map")
    x, y = page.evaluate("window.prefleet.map.cursor")
    for key, n in (("ArrowRight", (goal[0] - x) / 0.5), ("ArrowUp", (goal[1] - y) / 0.5)):
        for _ in range(abs(round(n))):
            page.keyboard.press(key if n > 0 else {"ArrowRight": "ArrowLeft", "ArrowUp": "ArrowDown"}[key])
    cur = page.evaluate("window.prefleet.map.cursor")
    assert cur == pytest.approx(goal, abs=0.26)
    page.keyboard.press("Space")
    page.wait_for_selector("#fix-preview")
    assert page.evaluate("window.prefleet.views.sessions.fix.via") == [cur]
    fix = page.evaluate("window.prefleet.views.sessions.fix.preview")
    assert min(np.hypot(p[0] - cur[0], p[1] - cur[1]) for p in fix["path"]["poses"]) < 0.5  # it passes there
    page.keyboard.press("Enter")
    page.wait_for_function("window.prefleet?.views?.sessions?.status.iteration === 1", timeout=120_000)
    s = ok(terminal.http.get(f"/sessions/{sid}", headers=auth("operator")))
    assert s["corrections"] == [1] and s["best"][0]["poses"] == fix["path"]["poses"] != shown
    if s["pending"] is not None:  # the next path, found fine by its key
        page.wait_for_selector("#fine")
        # the push can draw the next path before the correction's reply is back: its key counts once
        # the page has left correcting (a key pressed while correcting is the correction tool's)
        page.wait_for_function("(v => !v.blocked() && v.queryMode !== 'correct')(window.prefleet.views.sessions)")
        page.locator("body").press("f")
        page.wait_for_function("window.prefleet?.views?.sessions?.status.iteration === 2", timeout=120_000)


def test_a_proposal_being_edited_and_a_correction_being_drawn_when_someone_else_answers(
    terminal: Terminal, page_for: Pages
) -> None:
    c, op = terminal.http, auth("operator")
    a = avoided_area(terminal, "meanwhile")
    sid = a["sid"]
    corrected = {"iteration": a["q"]["iteration"], "correction": {"via": [list(a["target"])]}}
    s = ok(c.post(f"/sessions/{sid}/answers", json=corrected, headers=op))
    [proposal] = s["proposals"]
    n = proposal["proposal_id"]
    manager = page_for("fleet-manager", path=f"/ui/sessions/{sid}")
    manager.click(".proposal-edit-open")
    manager.select_option(f"#proposal-{n}-kind", "speed_limit_zone")
    manager.fill(f"#proposal-{n}-name", "Packing area")  # typing, the focus in the field
    page = page_for("operator", path=f"/ui/sessions/{sid}")
    page.click("#correct")
    page.mouse.click(*screen(page, *a["grab"]))  # one via-point, not sent
    page.wait_for_selector("#fix-count")
    page.wait_for_function("document.querySelector('#fix-count').textContent === '1 via-point'")

    it = s["pending"]["iteration"]
    ok(c.post(f"/sessions/{sid}/answers", json={"iteration": it, "choice": "a"}, headers=auth("admin")))
    shown = f"document.querySelector('#query-task')?.textContent.startsWith('Iteration {it + 1}:')"
    manager.wait_for_function(shown, timeout=60_000)
    # the push redrew the panel: the edit is as the manager left it (reset to the proposal, before)
    assert manager.input_value(f"#proposal-{n}-name") == "Packing area"
    assert manager.input_value(f"#proposal-{n}-kind") == "speed_limit_zone"
    assert manager.evaluate("document.activeElement.id") == f"proposal-{n}-name"
    # the operator is told the correction was not sent (it vanished without a word, before)
    page.wait_for_function(shown, timeout=60_000)
    assert page.locator("#correcting").count() == 0
    assert f"Iteration {it} was answered meanwhile: your correction (1 via-point) was not sent" in page.text_content(
        "#notice"
    )
    # leaving a correction not sent, or an edit not saved, asks first (both were dropped without a word, before)
    page.click("#correct")
    page.mouse.click(*screen(page, *a["grab"]))
    page.wait_for_function("document.querySelector('#fix-count')?.textContent === '1 via-point'")
    page.click("nav [data-view=robots]")
    page.wait_for_selector("#confirm-discard")
    assert f"correction of iteration {it + 1} (1 via-point) is not sent" in page.text_content("#confirm-discard")
    page.click("#confirm-discard-cancel")
    assert page.url.endswith(f"/ui/sessions/{sid}")
    assert len(page.evaluate("window.prefleet.views.sessions.fix.via")) == 1
    page.click("nav [data-view=robots]")
    page.click("#confirm-discard-ok")
    page.wait_for_selector("#robots, #panel h2:text('Robots')")
    assert page.url.endswith("/ui/robots")
    manager.click("a.back")  # to all sessions
    manager.wait_for_selector("#confirm-discard")
    assert f"edit of proposed rule {n} is not saved" in manager.text_content("#confirm-discard")
    manager.click("#confirm-discard-cancel")

    manager.click(".proposal-save")
    manager.wait_for_function("window.prefleet?.views?.sessions?.status.spec_version === 2", timeout=120_000)
    rule = ok(c.get("/specs/meanwhile/versions/2", headers=op))["geojson"]["features"][-1]
    assert rule["properties"]["name"] == "Packing area" and rule["properties"]["kind"] == "speed_limit_zone"
