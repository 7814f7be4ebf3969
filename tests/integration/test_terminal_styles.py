"""Driving styles in the operator terminal (Chromium via Playwright): the table and the comparison."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest

from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg
from tests.integration.conftest import open_fleet, store_site
from tests.integration.terminal_support import (
    Pages,
    Terminal,
    accessible,
    auth,
    needs_browser,
    overflowing,
    screen,
    shot,
)
from tests.shared.control_sets.conftest import FAMILY, SMALL
from tests.style_example import FLOOR, demonstration_csvs, small_style

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser


@pytest.fixture(scope="module")
def terminal(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Terminal]:
    tmp = tmp_path_factory.mktemp("styles")
    with open_fleet(tmp) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
        fleet.learner()
        store_site(fleet, "wh")
        yield Terminal(fleet, fleet.gateway(), Path(tmp) / "unused.jsonl")


def test_the_styles_view_lists_a_robot_type_and_compares_its_control_sets(terminal: Terminal, page_for: Pages) -> None:
    style = small_style().to_dict()
    r = terminal.http.put("/robot-types/tugger/style", json={"style": style}, headers=auth("fleet-manager"))
    assert r.status_code == 200, r.text
    viewer = page_for("viewer", "/ui/styles")
    row = viewer.locator("#styles tr[data-type='tugger'] td")
    row.first.wait_for()
    cells = row.all_inner_texts()
    assert cells[:3] == ["tugger", "v1", "careful"] and cells[4] == "8" and cells[6] == f"{style['t_error']:.3f}"
    assert viewer.locator("#compare").count() == 0  # a viewer may not plan

    page = page_for("operator", "/ui/styles")
    page.wait_for_selector("#compare")
    start, goal = page.eval_on_selector("#cmp-from", "e => e.value"), page.eval_on_selector("#cmp-to", "e => e.value")
    page.click("#cmp-go")
    page.wait_for_selector("#compare-result")
    shown = page.locator("#compare-result tr[data-set] td.duration").all_inner_texts()
    body = {"spec_id": "wh", "robot_type": "tugger", "tasks": [{"from": start, "to": goal}]}
    api = terminal.http.post("/plan/compare", json=body, headers=auth("operator")).json()
    assert shown == [f"{s['total_travel_time']:.1f} s" for s in api["sets"]]
    assert page.evaluate("window.prefleet.map.layers.paths.map(p => p.label)") == ["full", "learned"]
    accessible(page, "styles")
    shot(page, "styles-compare.png")


def test_the_comparison_plans_on_the_chosen_specifications_map_with_ends_picked_on_it(
    terminal: Terminal, page_for: Pages
) -> None:
    style = small_style().to_dict()
    r = terminal.http.put("/robot-types/tugger/style", json={"style": style}, headers=auth("fleet-manager"))
    assert r.status_code == 200, r.text
    floor = terminal.fleet.call()(ops.MAP_PUT, st.MapPut(map=GridMsg.of(FLOOR))).map_hash  # no points of interest
    zone = {"type": "Polygon", "coordinates": [[[3.0, 3.0], [5.0, 3.0], [5.0, 5.0], [3.0, 5.0], [3.0, 3.0]]]}
    pallets = {"type": "Feature", "id": "pallets", "geometry": zone, "properties": {"kind": "avoid_zone"}}
    body = {"spec_id": "yard", "map_hash": floor, "geojson": {"type": "FeatureCollection", "features": [pallets]}}
    assert terminal.http.post("/specs", json=body, headers=auth("fleet-manager")).status_code == 201

    page = page_for("operator", "/ui/styles")
    page.wait_for_selector("#compare")
    page.select_option("#cmp-spec", "wh")
    page.select_option("#cmp-spec", "yard")
    # the chosen specification's map (the first one's stayed, with its points of interest, before)
    page.wait_for_function(f"window.prefleet.map.grid.cols === {FLOOR.cols}")
    assert page.eval_on_selector_all("#cmp-from option", "os => os.map(o => o.textContent)") == [
        "– pick it on the map –"
    ]
    assert page.is_disabled("#cmp-go")
    page.click("#cmp-from-pick")
    page.mouse.click(*screen(page, 0.5, 0.5))
    page.click("#cmp-to-pick")
    page.mouse.click(*screen(page, 6.5, 7.5))
    page.click("#cmp-go")
    page.wait_for_selector("#compare-result")
    assert page.locator("#error:not([hidden])").count() == 0
    shown = page.locator("#compare-result tr[data-set] td.duration").all_inner_texts()
    task = {"start": {"x": 0.5, "y": 0.5}, "goal": {"x": 6.5, "y": 7.5}}
    want = {"spec_id": "yard", "robot_type": "tugger", "tasks": [task]}
    api = terminal.http.post("/plan/compare", json=want, headers=auth("operator")).json()
    assert shown == [f"{s['total_travel_time']:.1f} s" for s in api["sets"]]
    accessible(page, "styles, ends picked on the map")
    # a session on the robot type's lattice says so (it read like one on the site's lattice)
    create = {"spec_id": "yard", "tasks": [task], "budget": 3, "robot_type": "tugger"}
    session = terminal.http.post("/sessions", json=create, headers=auth("operator"))
    assert session.status_code == 201, session.text
    made = session.json()
    page.goto(f"{terminal.url}/ui/sessions/{made['session_id']}")
    page.wait_for_selector("#session-what")
    style = f"robot type tugger (driving style v{made['params']['style_version']})"
    assert (
        page.text_content("#session-what")
        == f"deterministic (ruleSearch) on yard v1, planned on the learned control set of {style}"
    )

    page.set_viewport_size({"width": 390, "height": 844})
    assert overflowing(page) == [] and page.evaluate("document.documentElement.scrollWidth") <= 390


def test_a_fleet_manager_learns_a_style_from_demonstrations_uploaded_through_the_page(
    terminal: Terminal, page_for: Pages, tmp_path: Path
) -> None:
    floor = terminal.fleet.call()(ops.MAP_PUT, st.MapPut(map=GridMsg.of(FLOOR))).map_hash
    body = {"spec_id": "demo-floor", "map_hash": floor, "geojson": {"type": "FeatureCollection", "features": []}}
    assert terminal.http.post("/specs", json=body, headers=auth("fleet-manager")).status_code == 201
    drives = []
    for i, text in enumerate(demonstration_csvs()):
        drives.append(tmp_path / f"drive-{i}.csv")
        drives[-1].write_text(text)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,heading,speed\n0,1,2,x,1\n")
    assert page_for("operator", "/ui/styles").locator("#demo-form").count() == 0  # style.write only

    page = page_for("fleet-manager", "/ui/styles")
    page.wait_for_selector("#demo-form")  # there was no way to learn one in the page, before
    page.fill("#demo-type", "picker")
    page.select_option("#demo-spec", label="demo-floor")
    page.set_input_files("#demo-files", [str(bad)])
    page.click("#demo-go")
    page.wait_for_selector("#demo-error:not([hidden])")
    assert "bad.csv:line 2" in page.text_content("#demo-error") and page.is_hidden("#error")
    assert all(s["robot_type"] != "picker" for s in terminal.http.get("/robot-types", headers=auth("viewer")).json())
    degrees = tmp_path / "degrees.csv"  # headings in degrees: refused at once, naming the line
    degrees.write_text("t,x,y,heading,speed\n0,1,2,90,1\n1,1,3,90,1\n2,1,4,90,1\n")
    page.set_input_files("#demo-files", [str(drives[0]), str(degrees)])
    page.click("#demo-go")
    page.wait_for_function("document.querySelector('#demo-error').textContent.startsWith('degrees.csv:line 2')")
    assert "radians" in page.text_content("#demo-error") and page.is_hidden("#error")
    still = tmp_path / "still.csv"  # well-formed, but it ends within a lattice step: the worker finds it, in the job
    still.write_text("t,x,y,heading,speed\n0,1,2,0,0.5\n1,1.5,2,0,0.5\n")
    page.set_input_files("#demo-files", [str(still)])
    page.click("#demo-go")
    page.wait_for_function("document.querySelector('#demo-error').textContent.startsWith('still.csv:goal')")
    assert page.is_hidden("#error")  # before, a drive the map could not hold was a banner about "task demo-0"
    [failed] = terminal.http.get("/style-jobs", headers=auth("viewer")).json()
    assert (failed["robot_type"], failed["status"]) == ("picker", "failed")

    page.set_input_files("#demo-files", [str(p) for p in drives])
    page.fill("#demo-k", "8")
    page.click("#demo-form summary")
    page.fill("#demo-neighbourhood", json.dumps(SMALL.to_dict()))
    page.fill("#demo-family", json.dumps(FAMILY.to_dict()))
    page.fill("#demo-samples", "8")
    accessible(page, "learning a style")
    page.click("#demo-go")
    # the job is listed (and said in the notice) as running once it runs, not as queued until it ends
    page.wait_for_selector("#style-jobs li[data-status='running']")
    assert "Learning the style of picker from 2 drives: running since" in page.text_content("#notice")
    page.wait_for_selector("#styles tr[data-type='picker']", timeout=120_000)
    [learned] = [
        s for s in terminal.http.get("/robot-types", headers=auth("viewer")).json() if s["robot_type"] == "picker"
    ]
    assert (learned["k"], learned["demonstrations"], learned["author"]) == (8, 2, "dev-fleet-manager via gateway")
    cells = page.locator("#styles tr[data-type='picker'] td").all_inner_texts()
    assert cells[1] == "v1" and cells[-1] == "2" and cells[6] == f"{learned['t_error']:.3f}"
    assert "Learned picker v1 from 2 demonstrations" in page.text_content("#notice")
    done = terminal.http.get("/style-jobs", headers=auth("viewer")).json()[0]  # learned as a background job
    assert (done["robot_type"], done["status"], done["version"]) == ("picker", "done", 1)


def test_the_robots_view_says_which_driving_style_each_robot_drives(terminal: Terminal, page_for: Pages) -> None:
    put = {"style": small_style().to_dict()}
    version = terminal.http.put("/robot-types/tugger/style", json=put, headers=auth("fleet-manager")).json()["version"]
    task = {"from": "dock-1", "to": "rack-3b"}
    styled = {"robot_id": "robot-7", "spec_id": "wh", "task": task, "robot_type": "tugger"}
    plain = {"robot_id": "robot-8", "spec_id": "wh", "task": task}
    r = terminal.http.put("/fleet/assignments", json={"assignments": [styled, plain]}, headers=auth("fleet-manager"))
    assert r.status_code == 200, r.text
    page = page_for("viewer", "/ui/robots")
    page.wait_for_selector("tr[data-robot=robot-8] .style")
    # the table said spec, task and duration: not which control set the robot drives
    assert page.locator("#robots th").all_inner_texts()[5] == "driving style"  # after robot, position, state, heard
    assert page.text_content("tr[data-robot=robot-7] .style") == f"tugger v{version}, learned control set"
    assert page.text_content("tr[data-robot=robot-8] .style") == "none (the specification's lattice)"
    accessible(page, "robots with their driving styles")
    # a new fleet document reaches the page by push, with the style
    both = [styled, {**plain, "robot_type": "tugger"}]
    r = terminal.http.put("/fleet/assignments", json={"assignments": both}, headers=auth("fleet-manager"))
    assert r.status_code == 200, r.text
    said = f"tugger v{version}, learned control set"
    page.wait_for_function(f"document.querySelector('tr[data-robot=robot-8] .style')?.textContent === '{said}'")


def test_the_styles_view_draws_the_control_set_from_a_start_state(terminal: Terminal, page_for: Pages) -> None:
    style = small_style().to_dict()
    put = terminal.http.put("/robot-types/tugger/style", json={"style": style}, headers=auth("fleet-manager"))
    version = put.json()["version"]
    drawn = terminal.http.get("/robot-types/tugger/style/control-set", headers=auth("viewer")).json()
    page = page_for("viewer", "/ui/styles")
    page.wait_for_selector("#cs-drawing")  # the view gave the count of connections only, before
    page.select_option("#cs-type", "tugger")
    gap = f"gap {100 * style['solver']['gap']:.1f} % ({style['solver']['method']})"
    said = (
        f"tugger v{version} (careful): {len(style['connections'])} connections in all, at most k = {style['k']} per"
        f" start state; t-error {style['t_error']:.3f}; {gap}."
    )
    page.wait_for_function(f"document.querySelector('#cs-summary')?.textContent === {json.dumps(said)}")

    def ends(start: dict[str, float]) -> list[str]:
        return sorted(
            f"{p['end_x_m']:g},{p['end_y_m']:g},{p['end_heading_deg']:g},{p['end_speed_mps']:g}"
            for p in drawn["primitives"]
            if (p["start_heading_deg"], p["start_speed_mps"]) == (start["start_heading_deg"], start["start_speed_mps"])
        )

    starts = list({(p["start_heading_deg"], p["start_speed_mps"]): p for p in drawn["primitives"]}.values())
    assert len(starts) > 1
    for i, start in enumerate(starts[:2]):
        page.select_option("#cs-start", index=i)
        drawn_ends = "[...document.querySelectorAll('#cs-drawing .cs-primitive')].map(g => g.dataset.end).sort()"
        page.wait_for_function(
            f"JSON.stringify({drawn_ends}) === {json.dumps(json.dumps(ends(start), separators=(',', ':')))}"
        )
        # each connection is drawn along its trajectory: a path of many points, not a straight line
        counts = page.eval_on_selector_all("#cs-drawing polyline", "ls => ls.map(l => l.points.numberOfItems)")
        assert counts and all(n == len(drawn["primitives"][0]["points"]) > 2 for n in counts)
    assert overflowing(page) == []
    accessible(page, "a control set drawn")
    shot(page, "styles-control-set.png")
