"""Map & rules in a real browser: Debian's Chromium driven by Playwright, against a fleet on loopback.

One fleet serves every test of this module; each test starts from its own specification so none
sees another's edits. Screenshots go to ``$PREFLEET_ARTIFACTS`` (default ``out/artifacts``).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import pytest

from tests.integration.terminal_support import (
    Pages,
    Terminal,
    accessible,
    auth,
    click_world,
    corners,
    doc,
    drag_world,
    draw_rule,
    needs_browser,
    open_spec,
    overflowing,
    screen,
    shot,
)

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser


def select_rule(page: Any, rule_id: str) -> int:
    page.click(f"#rule-list li[data-rule='{rule_id}'] button")
    return int(page.evaluate("window.prefleet.views.rules.doc.selected"))


def test_a_fleet_manager_draws_a_one_way_road_and_an_avoid_zone_and_saves_them(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("draw")
    before = terminal.latest("draw")
    page = page_for("fleet-manager", "/ui/specs/draw")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'draw'")
    accessible(page, "Map & rules")
    n0 = page.locator("#rule-list li").count()
    draw_rule(page, "one_way_road", [(3.0, 2.0), (9.0, 2.0), (9.0, 3.5), (3.0, 3.5)])
    page.fill("#prop-id", "new-road")
    page.fill("#prop-name", "Loading lane")  # typing in the next field keeps the first one
    page.press("#prop-name", "Tab")
    page.fill("#prop-direction", "180")
    page.press("#prop-direction", "Tab")
    draw_rule(page, "avoid_zone", [(12.0, 5.0), (15.0, 5.0), (15.0, 8.0), (12.0, 8.0)])
    drag_world(page, (13.5, 6.5), (15.5, 6.5))  # the new zone is selected: dragging it moves it 2 m
    assert page.locator("#rule-list li").count() == n0 + 2
    page.fill("#save-message", "a one-way road and an avoid zone")
    page.click("#save-spec")
    page.wait_for_function("document.querySelector('#notice').textContent.includes('Saved draw version 2')")
    assert page.url.endswith("/ui/specs/draw")

    after = terminal.latest("draw")
    assert after["version"] == 2 and after["message"] == "a one-way road and an avoid zone"
    assert after["author"] == "dev-fleet-manager via gateway"
    new = {f["id"]: f for f in after["geojson"]["features"]}
    added = {k: v for k, v in new.items() if k not in {f["id"] for f in before["geojson"]["features"]}}
    road = added["new-road"]
    assert road["properties"]["name"] == "Loading lane" and road["properties"]["kind"] == "one_way_road"
    assert road["properties"]["direction"] == pytest.approx([-1.0, 0.0], abs=1e-6)
    [zone] = [f for k, f in added.items() if k != "new-road"]
    xs = [p[0] for p in zone["geometry"]["coordinates"][0]]
    assert min(xs) == pytest.approx(14.0, abs=0.3) and max(xs) == pytest.approx(17.0, abs=0.3)  # moved by 2 m
    # the diff names both new rules in words and marks them on the map
    page.select_option("#diff-a", "1")
    page.select_option("#diff-b", "2")
    page.click("#diff-run")
    page.wait_for_function("document.querySelector('#diff-out').textContent.includes('Loading lane')")
    assert zone["id"] in page.text_content("#diff-out .added")
    marks = page.evaluate("[...window.prefleet.map.highlight.marks.keys()]")
    assert set(marks) == {"new-road", zone["id"]}
    # revert to version 1: a third version with the first one's rules
    page.click("#history li[data-version='1'] >> text=revert to")
    page.wait_for_function("document.querySelector('#notice').textContent.includes('Version 3 restores version 1')")
    reverted = terminal.latest("draw")
    assert reverted["version"] == 3 and reverted["geojson"]["features"] == before["geojson"]["features"]


def test_corners_are_dragged_added_and_removed_with_undo_and_redo(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("vertex")
    page = page_for("fleet-manager", "/ui/specs/vertex")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'vertex'")
    draw_rule(page, "avoid_zone", [(20.0, 10.0), (26.0, 10.0), (26.0, 14.0), (20.0, 14.0)])
    page.click("#save-spec")
    page.wait_for_function("window.prefleet?.views?.rules?.spec.version === 2")
    rule_id = doc(page)["features"][-1]["id"]
    original = corners(doc(page)["features"][-1])
    assert page.is_disabled("#save-spec")

    # dragging a rule that is not selected pans the map and changes nothing; a click only selects
    tx = page.evaluate("window.prefleet.map.tx")
    drag_world(page, (23.0, 12.0), (24.0, 12.0))
    assert page.evaluate("window.prefleet.map.tx") != tx
    assert corners(doc(page)["features"][-1]) == original and page.is_disabled("#save-spec")
    i = select_rule(page, rule_id)
    assert page.is_disabled("#save-spec") and doc(page)["edits"] == 0
    page.mouse.click(*screen(page, 23.0, 12.0))  # a plain click on the selected rule moves nothing
    assert corners(doc(page)["features"][i]) == original and page.is_disabled("#save-spec")

    # drag the corner (26, 14) to (27, 15): snapped to the 0.5 m grid
    drag_world(page, (26.0, 14.0), (27.04, 14.96))
    moved = corners(doc(page)["features"][i])
    assert moved[2] == [27.0, 15.0] and moved[:2] == original[:2] and not page.is_disabled("#save-spec")
    # drag the circle in the middle of the bottom edge down 1 m: a fifth corner
    drag_world(page, (23.0, 10.0), (23.0, 9.0))
    added = corners(doc(page)["features"][i])
    assert len(added) == 5 and added[1] == [23.0, 9.0]
    # double-click a corner removes it
    sx, sy = screen(page, 20.0, 14.0)
    page.mouse.dblclick(sx, sy)
    removed = corners(doc(page)["features"][i])
    assert len(removed) == 4 and [20.0, 14.0] not in removed
    shot(page, "editor-handles.png")
    assert doc(page)["edits"] == 3
    assert page.get_attribute("#undo", "aria-label") == "Undo remove corner"

    page.locator("body").press("Control+z")
    assert corners(doc(page)["features"][i]) == added
    page.click("#undo")
    assert corners(doc(page)["features"][i]) == moved
    page.locator("body").press("Control+z")
    assert corners(doc(page)["features"][i]) == original and page.is_disabled("#save-spec")
    page.locator("body").press("Control+Shift+z")
    page.click("#redo")
    assert corners(doc(page)["features"][i]) == added
    page.click("#save-spec")
    page.wait_for_function("window.prefleet?.views?.rules?.spec.version === 3")
    stored = next(f for f in terminal.latest("vertex")["geojson"]["features"] if f["id"] == rule_id)
    assert corners(stored) == added
    if os.environ.get("PREFLEET_SCREENSHOTS"):
        shutil.copy(Path("out/artifacts/editor-handles.png"), Path(os.environ["PREFLEET_SCREENSHOTS"]))


def test_unsaved_edits_are_guarded_old_versions_are_read_only_and_ids_are_never_reused(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("guard")
    v1 = terminal.latest("guard")
    moved = [dict(f) for f in v1["geojson"]["features"][1:]]  # version 2 drops the first rule
    r = terminal.http.post(
        "/specs/guard/versions",
        json={"base_version": 1, "geojson": {**v1["geojson"], "features": moved}, "message": "drop one"},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 201
    page = page_for("fleet-manager", "/ui/specs/guard")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.version === 2")
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)])
    first_new = doc(page)["features"][-1]["id"]
    # delete asks first; the next rule gets a new id, never the deleted one's
    page.click("#delete-rule")
    page.click("#confirm-delete-cancel")
    assert doc(page)["features"][-1]["id"] == first_new
    page.click("#delete-rule")
    page.click("#confirm-delete-ok")
    assert all(f["id"] != first_new for f in doc(page)["features"])
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)])
    second_new = doc(page)["features"][-1]["id"]
    assert second_new not in (first_new, v1["geojson"]["features"][0]["id"])

    # leaving by tab, by another version or by Back asks; "keep editing" keeps everything
    page.click("nav [data-view=sessions]")
    page.wait_for_selector("#confirm-discard")
    assert "unsaved edit" in page.text_content("#confirm-discard")
    page.click("#confirm-discard-cancel")
    assert page.url.endswith("/ui/specs/guard") and doc(page)["edits"] == 3
    page.click("#history li[data-version='1'] button[aria-label='View version 1']")
    page.click("#confirm-discard-cancel")
    assert doc(page)["features"][-1]["id"] == second_new
    page.click("#history li[data-version='1'] button[aria-label='View version 1']")
    page.click("#confirm-discard-ok")
    page.wait_for_selector("#readonly-banner")
    assert page.url.endswith("/ui/specs/guard/v/1")
    assert page.locator("#draw-rule").count() == 0 and page.locator("#save-spec").count() == 0
    accessible(page, "an old version")

    # editing from version 1 writes version 3 on top of the latest: no conflict
    page.click("#edit-from")
    page.wait_for_selector("#save-spec")
    page.click("#save-spec")
    page.wait_for_function("window.prefleet?.views?.rules?.spec.version === 3")
    assert terminal.latest("guard")["geojson"]["features"] == v1["geojson"]["features"]
    assert page.locator("#error:not([hidden])").count() == 0

    # page unload asks too
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)])
    with page.expect_event("dialog") as asked:  # the dialog itself, not 300 ms of waiting for it
        page.close(run_before_unload=True)
    assert asked.value.type == "beforeunload"
    asked.value.dismiss()


def test_a_rule_half_drawn_and_a_name_half_typed_are_guarded_too(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("unfinished")
    page = page_for("fleet-manager", "/ui/specs/unfinished")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'unfinished'")
    page.click("#draw-rule")
    click_world(page, [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0)], close=False)  # three corners, not finished
    page.click("nav [data-view=sessions]")  # left silently, the corners lost, before
    page.wait_for_selector("#confirm-discard")
    assert "being drawn (3 corners)" in page.text_content("#confirm-discard")
    page.click("#confirm-discard-cancel")
    assert page.url.endswith("/ui/specs/unfinished")
    assert len(page.evaluate("window.prefleet.views.rules.draft.points")) == 3
    page.click("#finish-draw")
    page.click("#save-spec")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.version === 2")

    # a name typed but not yet applied (it applies when the field loses focus): closing asks
    select_rule(page, doc(page)["features"][0]["id"])
    page.fill("#prop-name", "Typed, not yet applied")
    with page.expect_event("dialog") as asked:  # the page closed without asking, before
        page.close(run_before_unload=True)
    assert asked.value.type == "beforeunload"
    asked.value.dismiss()
    assert doc(page)["edits"] == 1 and doc(page)["features"][0]["properties"]["name"] == "Typed, not yet applied"


def test_a_stale_edit_shows_the_conflict_and_keeps_the_newer_version(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("stale")
    page = page_for("fleet-manager", "/ui/specs/stale")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'stale'")
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)])
    v1 = terminal.latest("stale")
    r = terminal.http.post(  # someone else saves first
        "/specs/stale/versions",
        json={"base_version": 1, "geojson": v1["geojson"], "message": "other edit"},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 201
    page.wait_for_function("document.querySelector('#notice').textContent.includes('saved version 2 meanwhile')")
    page.click("#save-spec")
    page.wait_for_selector("#error:not([hidden])")
    assert "changed this meanwhile" in page.text_content("#error-text")
    assert terminal.latest("stale")["message"] == "other edit"
    assert doc(page)["edits"] == 1  # the edit is still there


def test_edits_overtaken_by_another_version_are_put_on_top_of_it_and_saved_after_it(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("rebase")
    page = page_for("fleet-manager", "/ui/specs/rebase")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'rebase'")
    v1 = terminal.latest("rebase")
    first, second = (str(f["id"]) for f in v1["geojson"]["features"][:2])
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)])  # mine: a new zone
    drawn = str(doc(page)["features"][-1]["id"])
    page.click(f"li.rule[data-rule='{first}'] .rule-pick")  # mine: the first rule renamed
    page.fill("#prop-name", "Mine")
    page.press("#prop-name", "Tab")
    theirs = json.loads(json.dumps(v1["geojson"]))
    theirs["features"][0]["properties"]["name"] = "Theirs too"  # both rename the first rule
    theirs["features"][1]["properties"]["name"] = "Theirs"  # only they rename the second
    r = terminal.http.post(
        "/specs/rebase/versions",
        json={"base_version": 1, "geojson": theirs, "message": "other edit"},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 201, r.text
    page.wait_for_selector("#behind-banner")  # before, the only way on was to discard the edits
    assert "Put my edits on top of version 2" in page.text_content("#rebase")
    page.click("#rebase")
    page.wait_for_function(
        "document.querySelector('#notice').textContent.startsWith('Your edits are on top of version 2')"
    )
    assert f"changed {first} too: yours replace its" in page.text_content("#notice")
    names = {str(f["id"]): f["properties"].get("name") for f in doc(page)["features"]}
    assert (names[first], names[second], drawn in names) == ("Mine", "Theirs", True)
    assert page.locator("#behind-banner").count() == 0 and doc(page)["edits"] == 1
    page.fill("#save-message", "mine on top of theirs")
    page.click("#save-spec")  # the rebase notice already said "Saving makes version 3"
    page.wait_for_function("document.querySelector('#notice').textContent.includes('Saved rebase version 3')")
    v3 = terminal.latest("rebase")
    saved = {str(f["id"]): f["properties"].get("name") for f in v3["geojson"]["features"]}
    assert (v3["version"], v3["parent"], v3["message"]) == (3, 2, "mine on top of theirs")
    assert (saved[first], saved[second], drawn in saved, len(saved)) == ("Mine", "Theirs", True, len(names))


def test_an_invalid_polygon_shows_the_servers_error_next_to_the_rule(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("invalid")
    page = page_for("fleet-manager", "/ui/specs/invalid")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'invalid'")
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (8.0, 8.0), (8.0, 3.0), (3.0, 8.0)])  # a bow-tie
    page.click("#save-spec")
    err = page.wait_for_selector(".rule-error")
    text = err.text_content()
    assert "geometry.coordinates" in text and "simple polygon" in text and "Self-intersection" in text
    assert text.count("geometry.coordinates") == 1, text  # the field named once
    assert "rule selected" in (page.locator("li.rule", has=page.locator(".rule-error")).get_attribute("class") or "")
    assert terminal.latest("invalid")["version"] == 1  # nothing stored
    page.click("#delete-rule")
    page.click("#confirm-delete-ok")
    assert page.locator(".rule-error").count() == 0


def test_a_cleared_speed_limit_or_direction_is_not_read_as_zero(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("cleared")
    page = page_for("fleet-manager", "/ui/specs/cleared")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'cleared'")
    page.click("li[data-rule='cross-aisle-1'] .rule-pick")
    before = page.input_value("#prop-direction")
    assert before == "90"
    page.fill("#prop-direction", "")
    page.press("#prop-direction", "Tab")
    assert page.input_value("#prop-direction") == before and doc(page)["edits"] == 0  # put back, no edit
    page.click("li[data-rule='dock-apron'] .rule-pick")
    page.fill("#prop-speed", "")
    page.press("#prop-speed", "Tab")
    page.click("#save-spec")
    err = page.wait_for_selector("li[data-rule='dock-apron'] .rule-error").text_content()
    assert "max_speed: expected a positive speed limit" in err and "got" not in err, err  # not "got 0"
    assert terminal.latest("cleared")["version"] == 1


def test_an_operator_cannot_edit_rules_a_viewer_reads_a_rule_and_the_api_refuses(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("readonly")
    page = page_for("operator")
    page.click("nav [data-view=rules]")
    open_spec(page, "readonly")
    for control in ("#editor", "#draw-rule", "#save-spec", "#new-kind", "#delete-rule", "#undo"):
        assert page.locator(control).count() == 0, control
    assert page.locator("#rule-list li").count() > 0
    v = terminal.latest("readonly")
    r = terminal.http.post(
        "/specs/readonly/versions",
        json={"base_version": 1, "geojson": v["geojson"], "message": "x"},
        headers=auth("operator"),
    )
    assert r.status_code == 403 and r.json()["error"]["code"] == "forbidden"
    page.evaluate("window.prefleet.api.token = 'wrong-token'")
    page.click("nav [data-view=sessions]")
    page.wait_for_selector("#error:not([hidden])")
    assert "token was not accepted" in page.text_content("#error-text")

    # a corner with float noise, as an import can write it, is shown to the micrometre
    first = v["geojson"]["features"][0]
    ring = first["geometry"]["coordinates"][0]
    x0 = ring[0][0]
    noisy = {
        **first,
        "geometry": {
            **first["geometry"],
            "coordinates": [[[x0 + 1e-12, ring[0][1]], *ring[1:-1], [x0 + 1e-12, ring[0][1]]]],
        },
    }
    r = terminal.http.post(
        "/specs/readonly/versions",
        json={"base_version": 1, "geojson": {**v["geojson"], "features": [noisy, *v["geojson"]["features"][1:]]}},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 201, r.text
    viewer = page_for("viewer", "/ui/specs/readonly")
    viewer.wait_for_function("window.prefleet?.views?.rules?.spec?.version === 2")
    viewer.click(f"#rule-list li[data-rule='{first['id']}'] button")
    details = viewer.text_content("[data-testid=rule-props]") or ""
    assert first["properties"]["name"] in details and "Corners" in details
    assert repr(x0 + 1e-12) not in details and f"({x0:g}, " in details
    assert viewer.locator("#prop-id").count() == 0  # read, not edit
    drag_world(viewer, (10.0, 10.0), (12.0, 10.0))  # a viewer's drag pans, never edits
    assert doc(viewer)["edits"] == 0


@pytest.mark.parametrize("size", [(768, 1000), (390, 844)])
def test_the_map_stays_usable_on_a_narrow_screen(terminal: Terminal, page_for: Pages, size: tuple[int, int]) -> None:
    terminal.new_spec(f"narrow{size[0]}")
    page = page_for("fleet-manager", f"/ui/specs/narrow{size[0]}", viewport=size)
    page.wait_for_function(f"window.prefleet?.views?.rules?.spec?.spec_id === 'narrow{size[0]}'")
    m = page.locator("#map").bounding_box()
    panel = page.locator("aside").bounding_box()
    assert m["width"] >= size[0] - 20 and m["height"] >= 300  # the whole width for the map
    assert panel["y"] >= m["y"] + m["height"] - 1  # the panel below it
    assert page.evaluate("document.documentElement.scrollWidth") <= size[0]  # nothing runs off the side
    accessible(page, f"Map & rules at {size[0]} px")


@pytest.mark.parametrize("size", [(1400, 860), (390, 844)])
def test_the_start_form_fits_the_panel(terminal: Terminal, page_for: Pages, size: tuple[int, int]) -> None:
    terminal.new_spec(f"form{size[0]}")
    page = page_for("operator", "/ui/sessions", viewport=size)
    page.wait_for_selector("#session-strategy")
    page.click("#add-task")
    page.wait_for_selector("#task-rows li")
    assert overflowing(page) == []  # the strategy menu's long entries once pushed the form past the panel
    assert page.evaluate("document.documentElement.scrollWidth") <= size[0]
