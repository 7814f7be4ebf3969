"""Your own site through the page: a ROS map uploaded, rules and points of interest drawn on it,
a session whose tasks are clicked on the map; a Nav2 site imported, and its errors shown next to
the file. One fleet for the module."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shared.maps.grid import OccupancyGrid
from shared.maps.ros import save_ros_map
from shared.sites.depot import DEPOT_DIR
from tests.integration.terminal_support import (
    Pages,
    Terminal,
    accessible,
    auth,
    click_world,
    doc,
    drag_world,
    draw_rule,
    needs_browser,
    screen,
)

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser


def own_map(folder: Path) -> list[str]:
    """A 20 x 15 m hall at 0.05 m (400 x 300 cells): walls around, one block in the middle."""
    cells = np.zeros((300, 400), dtype=np.int8)
    cells[:4, :] = cells[-4:, :] = cells[:, :4] = cells[:, -4:] = 100
    cells[120:180, 170:230] = 100
    yaml = save_ros_map(OccupancyGrid(cells, 0.05, (0.0, 0.0), (), "hall"), folder / "hall.yaml")
    return [str(yaml), str(yaml.with_suffix(".pgm"))]


def test_a_session_on_an_uploaded_map_with_tasks_clicked_on_the_map(
    terminal: Terminal, page_for: Pages, tmp_path: Path
) -> None:
    page = page_for("fleet-manager", "/ui/sites/new")
    page.wait_for_selector("#upload-form")
    accessible(page, "New site")
    files = own_map(tmp_path)
    page.fill("#upload-spec", "hall")
    page.set_input_files("#upload-files", files[:1])  # the YAML without its image: refused, said next to it
    page.click("#upload-go")
    page.wait_for_selector("#upload-files-error:not([hidden])")
    assert "hall.pgm" in page.text_content("#upload-files-error")
    page.set_input_files("#upload-files", files)
    page.click("#upload-go")
    page.wait_for_function("location.pathname === '/ui/specs/hall'")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'hall'")
    assert page.locator("#rule-list li").count() == 0 and page.evaluate("window.prefleet.map.grid.cols") == 400
    # a rule and two points of interest, one renamed, one moved by dragging
    draw_rule(page, "avoid_zone", [(8.0, 1.0), (12.0, 1.0), (12.0, 5.5), (8.0, 5.5)])  # south of the block
    for x, y in ((2.0, 2.0), (17.0, 12.0)):
        page.click("#add-poi")
        click_world(page, [(x, y)], close=False)
    page.fill("#poi-name", "bay-east")
    page.press("#poi-name", "Tab")
    drag_world(page, (17.0, 12.0), (17.5, 11.0))
    assert [(p["name"], p["x"], p["y"]) for p in doc(page)["pois"]] == [("point-1", 2.0, 2.0), ("bay-east", 17.5, 11.0)]
    page.click("#save-spec")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.version === 2")
    h = terminal.latest("hall")["map_hash"]
    stored = terminal.http.get(f"/maps/{h}", headers=auth("viewer")).json()["points_of_interest"]
    assert [p["name"] for p in stored] == ["point-1", "bay-east"]

    # a session whose task is clicked on the map, the start's heading given by dragging
    page.click("nav [data-view=sessions]")
    page.select_option("#session-spec", "hall")
    page.wait_for_function("window.prefleet?.views?.sessions?.listed === 'hall'")  # drawn: typing now stays
    page.fill("#session-budget", "2")
    page.click("#add-task")
    page.click(".pick-start")
    page.mouse.move(*screen(page, 3.0, 7.0))
    page.mouse.down()
    page.mouse.move(*screen(page, 3.0, 9.0), steps=5)  # north: heading 2 (90 degrees)
    page.mouse.up()
    page.click(".pick-goal")
    page.mouse.click(*screen(page, 16.0, 7.0))
    assert page.input_value(".heading >> nth=0") == "2"
    page.click("#start-session")
    page.wait_for_selector("#path-a, #learned", timeout=120_000)
    sid = page.evaluate("window.prefleet.views.sessions.sessionId")
    [task] = terminal.http.get(f"/sessions/{sid}", headers=auth("operator")).json()["tasks"]
    assert (task["start"]["x"], task["start"]["y"], task["start"]["heading"]) == (3.0, 7.0, 2)
    assert (task["goal"]["x"], task["goal"]["y"]) == (16.0, 7.0)
    for answered in (1, 2):  # the page's session state says whether a query is open (the result is drawn after it)
        it = page.evaluate("window.prefleet.views.sessions.status.pending?.iteration ?? null")
        if it is None:  # ended early: no new path to show
            break
        r = terminal.http.post(f"/sessions/{sid}/answers", json={"iteration": it, "choice": "b"}, headers=auth("admin"))
        assert r.status_code == 200, r.text
        page.wait_for_function(f"(window.prefleet?.views?.sessions?.status?.iteration ?? 0) >= {answered}")
    page.wait_for_selector("#learned", timeout=120_000)
    assert page.locator("#learned > li").count() == 1


def test_a_nav2_site_imported_through_the_page(terminal: Terminal, page_for: Pages, tmp_path: Path) -> None:
    page = page_for("fleet-manager", "/ui/sites/new")
    page.wait_for_selector("#nav2-form")
    d = Path(DEPOT_DIR)
    page.fill("#nav2-spec", "depot-ui")
    page.set_input_files("#nav2-map", [str(d / "depot.yaml"), str(d / "depot.pgm")])
    page.click("#nav2-go")  # no mask and no graph: nothing to make rules from
    page.wait_for_selector("#nav2-keepout-error:not([hidden])")
    assert "at least one rule" in page.text_content("#nav2-keepout-error")
    page.set_input_files("#nav2-keepout", [str(d / "depot_keepout.yaml"), str(d / "depot_keepout.pgm")])
    page.set_input_files("#nav2-speed", [str(d / "depot_speed.yaml"), str(d / "depot_speed.pgm")])
    page.set_input_files("#nav2-graph", str(d / "depot_graph.geojson"))
    page.click("#nav2-go")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'depot-ui'", timeout=120_000)
    assert page.url.endswith("/ui/specs/depot-ui")
    rules = len(terminal.latest("depot-ui")["geojson"]["features"])
    assert rules > 0 and page.locator("#rule-list li").count() == rules
    assert f"{rules} rules" in page.text_content("#notice")
    assert page.locator("#poi-list li").count() > 0  # route nodes became points of interest
    node = terminal.http.get(f"/maps/{terminal.latest('depot-ui')['map_hash']}", headers=auth("viewer"))
    first = node.json()["points_of_interest"][0]
    assert page.text_content("#poi-list li >> nth=0") == f"{first['name']} ({first['x']:.2f}, {first['y']:.2f})"

    # the same id again: said next to the id, as the server says it (nobody changed anything meanwhile)
    page.goto(f"{terminal.url}/ui/sites/new")
    page.wait_for_selector("#nav2-form")
    page.fill("#nav2-spec", "depot-ui")
    page.set_input_files("#nav2-map", [str(d / "depot.yaml"), str(d / "depot.pgm")])
    page.set_input_files("#nav2-graph", str(d / "depot_graph.geojson"))
    page.click("#nav2-go")
    page.wait_for_selector("#nav2-spec-error:not([hidden])")
    assert page.text_content("#nav2-spec-error") == "Spec 'depot-ui' already exists."
    assert page.is_hidden("#error")
    # a ROS map uploaded under a taken id: refused before the map is sent
    posted: list[str] = []
    page.on("request", lambda r: posted.append(r.url) if r.method == "POST" else None)
    page.fill("#upload-spec", "depot-ui")
    page.set_input_files("#upload-files", [str(d / "depot.yaml"), str(d / "depot.pgm")])
    page.click("#upload-go")
    page.wait_for_selector("#upload-spec-error:not([hidden])")
    assert page.text_content("#upload-spec-error") == "Spec 'depot-ui' already exists."
    assert posted == []
    # a YAML without its image: the file is named as it was uploaded (not capitalised)
    page.fill("#nav2-spec", "depot-ui-2")
    page.set_input_files("#nav2-map", [str(d / "depot.yaml")])
    page.click("#nav2-go")
    page.wait_for_selector("#nav2-map-error:not([hidden])")
    assert page.text_content("#nav2-map-error").startswith("depot.yaml:image: expected the name of an image file")
    assert page.is_hidden("#nav2-spec-error") and page.is_hidden("#error")
    # an image over the request limit: said next to the file that made the request too large
    huge = tmp_path / "huge.pgm"
    huge.write_bytes(b"\0" * (33 * 2**20))
    page.set_input_files("#nav2-map", [str(d / "depot.yaml"), str(huge)])
    page.click("#nav2-go")
    page.wait_for_function("document.querySelector('#nav2-map-error').textContent.includes('huge.pgm')")
    said = page.text_content("#nav2-map-error")
    assert said.startswith("huge.pgm is 33.0 MiB: body: expected a request body of at most 33,554,432 bytes"), said
    assert page.is_hidden("#error")
