"""The operator terminal in a real browser: Debian's Chromium driven by Playwright, against a fleet on loopback.

One fleet (router, spec_store, a planner, the learner, three robots, the gateway) serves every
test of this module; each test starts from its own specification so none sees another's edits.
Screenshots of the query and result views go to ``$PREFLEET_ARTIFACTS`` (default ``out/artifacts``).
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from shared.contracts import ops
from shared.contracts import store as st
from tests.integration.conftest import Fleet, open_fleet, store_site

playwright_api = pytest.importorskip("playwright.sync_api")
CHROMIUM = Path(os.environ.get("PREFLEET_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--headless",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]
ARTIFACTS = Path(os.environ.get("PREFLEET_ARTIFACTS", "out/artifacts"))
pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason=f"no browser at {CHROMIUM} (Debian package chromium)")


def auth(role: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {DEVELOPMENT_TOKENS[role]}"}


class Terminal:
    """The fleet and gateway URL shared by the module's tests."""

    def __init__(self, fleet: Fleet, url: str, record: Path) -> None:
        self.fleet, self.url, self.record = fleet, url, record
        self.http = httpx.Client(base_url=url, timeout=120)

    def new_spec(self, spec_id: str) -> None:
        store_site(self.fleet, spec_id)

    def latest(self, spec_id: str) -> dict[str, Any]:
        return self.fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id=spec_id)).model_dump(mode="json")


@pytest.fixture(scope="module")
def terminal(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Terminal]:
    tmp = tmp_path_factory.mktemp("terminal")
    with open_fleet(tmp) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
        fleet.learner()
        record = tmp / "robots.jsonl"
        fleet.robots(3, record)
        yield Terminal(fleet, fleet.gateway(), record)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def page_for(browser: Any, terminal: Terminal) -> Iterator[Any]:
    """``page_for(role)``: a fresh browser context logged in with that role's token."""
    contexts: list[Any] = []
    errors: list[str] = []

    def open_page(role: str) -> Any:
        ctx = browser.new_context(viewport={"width": 1400, "height": 860})
        contexts.append(ctx)
        page = ctx.new_page()
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"{terminal.url}/ui/")
        page.fill("#token", DEVELOPMENT_TOKENS[role])
        page.click("#login-button")
        page.wait_for_selector("#main:not([hidden])")
        page.wait_for_function("window.prefleet.map.grid !== null")
        return page

    yield open_page
    for ctx in contexts:
        ctx.close()
    assert errors == [], errors  # no uncaught script error on any page


def click_world(page: Any, points: list[tuple[float, float]], *, close: bool = True) -> None:
    """Click map points given in metres (the last one double-clicked to close a polygon)."""
    box = page.locator("#map").bounding_box()
    for k, (x, y) in enumerate(points):
        sx, sy = page.evaluate(f"window.prefleet.map.toScreen([{x}, {y}])")
        if close and k == len(points) - 1:
            page.mouse.dblclick(box["x"] + sx, box["y"] + sy)
        else:
            page.mouse.click(box["x"] + sx, box["y"] + sy)


def open_spec(page: Any, spec_id: str) -> None:
    page.select_option("#spec-pick", spec_id)
    page.wait_for_function(f"window.prefleet.views.rules.spec?.spec_id === '{spec_id}'")


def draw_rule(page: Any, kind: str, points: list[tuple[float, float]]) -> None:
    page.select_option("#new-kind", kind)
    page.click("#draw-rule")
    click_world(page, points)
    page.wait_for_selector("[data-testid=rule-props]")


def test_a_fleet_manager_draws_a_one_way_road_and_an_avoid_zone_and_saves_them(
    terminal: Terminal, page_for: Any
) -> None:
    terminal.new_spec("draw")
    before = terminal.latest("draw")
    page = page_for("fleet-manager")
    open_spec(page, "draw")
    n0 = page.locator("#rule-list li").count()
    draw_rule(page, "one_way_road", [(3.0, 2.0), (9.0, 2.0), (9.0, 3.5), (3.0, 3.5)])
    page.fill("#prop-id", "new-road")
    page.press("#prop-id", "Tab")
    page.fill("#prop-direction", "180")
    page.press("#prop-direction", "Tab")
    draw_rule(page, "avoid_zone", [(12.0, 5.0), (15.0, 5.0), (15.0, 8.0), (12.0, 8.0)])
    # drag the new avoid zone 2 m to the right (map y up, screen y down)
    box = page.locator("#map").bounding_box()
    a = page.evaluate("window.prefleet.map.toScreen([13.5, 6.5])")
    b = page.evaluate("window.prefleet.map.toScreen([15.5, 6.5])")
    page.mouse.move(box["x"] + a[0], box["y"] + a[1])
    page.mouse.down()
    page.mouse.move(box["x"] + b[0], box["y"] + b[1], steps=5)
    page.mouse.up()
    assert page.locator("#rule-list li").count() == n0 + 2
    page.fill("#save-message", "a one-way road and an avoid zone")
    page.click("#save-spec")
    page.wait_for_function("document.querySelector('#notice').textContent.includes('Saved draw version 2')")

    after = terminal.latest("draw")
    assert after["version"] == before["version"] + 1 == 2
    assert after["message"] == "a one-way road and an avoid zone"
    assert after["author"] == "dev-fleet-manager"
    new = {f["id"]: f for f in after["geojson"]["features"]}
    old_ids = {f["id"] for f in before["geojson"]["features"]}
    added = {k: v for k, v in new.items() if k not in old_ids}
    assert len(added) == 2
    road = added["new-road"]
    assert road["properties"]["kind"] == "one_way_road"
    assert road["properties"]["direction"] == pytest.approx([-1.0, 0.0], abs=1e-6)
    [zone] = [f for k, f in added.items() if k != "new-road"]
    assert zone["properties"]["kind"] == "avoid_zone"
    xs = [p[0] for p in zone["geometry"]["coordinates"][0]]
    assert min(xs) == pytest.approx(14.0, abs=0.3) and max(xs) == pytest.approx(17.0, abs=0.3)  # moved by 2 m
    assert page.locator("#history li").count() == 2
    # the diff of the two versions names both new rules
    page.select_option("#diff-a", "1")
    page.select_option("#diff-b", "2")
    page.click("#diff-run")
    page.wait_for_function("document.querySelector('#diff-out').textContent.includes('new-road')")
    assert zone["id"] in page.text_content("#diff-out")
    # revert to version 1: a third version with the first one's rules
    page.click("#history li[data-version='1'] >> text=revert to")
    page.wait_for_function("document.querySelector('#notice').textContent.includes('Version 3 restores version 1')")
    reverted = terminal.latest("draw")
    assert reverted["version"] == 3 and reverted["geojson"]["features"] == before["geojson"]["features"]


def test_a_stale_edit_shows_the_conflict_and_keeps_the_newer_version(terminal: Terminal, page_for: Any) -> None:
    terminal.new_spec("stale")
    page = page_for("fleet-manager")
    open_spec(page, "stale")
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)])
    v1 = terminal.latest("stale")
    r = terminal.http.post(  # someone else saves first
        "/specs/stale/versions",
        json={"base_version": 1, "geojson": v1["geojson"], "message": "other edit"},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 201
    page.click("#save-spec")
    page.wait_for_selector("#error:not([hidden])")
    assert "changed this meanwhile" in page.text_content("#error-text")
    assert terminal.latest("stale")["message"] == "other edit"


def test_an_invalid_polygon_shows_the_servers_error_next_to_the_rule(terminal: Terminal, page_for: Any) -> None:
    terminal.new_spec("invalid")
    page = page_for("fleet-manager")
    open_spec(page, "invalid")
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (8.0, 8.0), (8.0, 3.0), (3.0, 8.0)])  # a bow-tie
    page.click("#save-spec")
    err = page.wait_for_selector(".rule-error")
    text = err.text_content()
    assert "geometry.coordinates" in text and "simple polygon" in text and "Self-intersection" in text
    assert "rule selected" in (page.locator("li.rule", has=page.locator(".rule-error")).get_attribute("class") or "")
    assert terminal.latest("invalid")["version"] == 1  # nothing stored
    # deleting the bad rule leaves the page consistent and saving is possible again
    page.click("#delete-rule")
    assert page.locator(".rule-error").count() == 0


def test_an_operator_cannot_edit_rules_and_the_api_refuses(terminal: Terminal, page_for: Any) -> None:
    terminal.new_spec("readonly")
    page = page_for("operator")
    page.click("nav [data-view=rules]")
    open_spec(page, "readonly")
    for control in ("#editor", "#draw-rule", "#save-spec", "#new-kind", "#delete-rule"):
        assert page.locator(control).count() == 0, control
    assert page.locator("#rule-list li").count() > 0  # the rules are shown, read-only
    v = terminal.latest("readonly")
    r = terminal.http.post(
        "/specs/readonly/versions",
        json={"base_version": 1, "geojson": v["geojson"], "message": "x"},
        headers=auth("operator"),
    )
    assert r.status_code == 403 and r.json()["error"]["code"] == "forbidden"
    # an API error reaches the page as a readable message, not a blank page
    page.evaluate("window.prefleet.api.token = 'wrong-token'")
    page.click("nav [data-view=sessions]")
    page.wait_for_selector("#error:not([hidden])")
    assert "token was not accepted" in page.text_content("#error-text")


def wait_iteration(page: Any, n: int, budget: int) -> None:
    page.wait_for_function(
        f"document.querySelector('#progress')?.textContent.startsWith('Iteration {n} of {budget}')", timeout=60_000
    )


def robot_lines(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_an_operator_answers_queries_by_mouse_and_keyboard_and_a_robot_gets_the_revised_path(
    terminal: Terminal, page_for: Any
) -> None:
    terminal.new_spec("learn")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    http = terminal.http
    task = {"from": "dock-1", "to": "rack-3b"}
    r = http.put(
        "/fleet/assignments",
        json={"assignments": [{"robot_id": "robot-2", "spec_id": "learn", "task": task}]},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 200, r.text
    viewer = page_for("viewer")
    viewer.wait_for_selector("tr[data-robot=robot-2] .spec-version")
    assert viewer.text_content("tr[data-robot=robot-2] .spec-version") == "learn v1"

    page = page_for("operator")
    page.select_option("#session-spec", "learn")
    page.wait_for_function("window.prefleet.views.sessions.formSpec === 'learn'")
    for _ in range(2):
        page.click("#add-task")
    page.locator(".task-from").nth(0).select_option("dock-1")
    page.locator(".task-to").nth(0).select_option("rack-3b")
    page.locator(".task-from").nth(1).select_option("dock-4")
    page.locator(".task-to").nth(1).select_option("rack-2a")
    budget = 6
    page.fill("#session-budget", str(budget))
    page.click("#start-session")
    page.wait_for_selector("#path-a", timeout=60_000)
    wait_iteration(page, 1, budget)
    # Figure 5.5: selecting a path highlights the rules it violates
    page.click("#path-b")
    lit = page.evaluate("[...window.prefleet.map.highlight.rules]")
    violated = page.locator("#path-b .violations li").all_text_contents()
    assert sorted(lit) == sorted({v.rsplit("/", 1)[0].split("/lane")[0] for v in violated})
    page.screenshot(path=str(ARTIFACTS / "query-view.png"))

    sid = page.evaluate("window.prefleet.views.sessions.sessionId")
    answers = [("mouse", "#prefer-b"), ("mouse", "#prefer-a"), ("keyboard", "b"), ("mouse", "#same"), ("keyboard", "a")]
    for i, (how, what) in enumerate(answers, start=1):
        wait_iteration(page, i, budget)
        if how == "mouse":
            page.click(what)
        else:
            page.locator("body").press(what)
        wait_iteration(page, i + 1, budget)  # the next query arrived by push
    # the last answer comes from another client; the page follows by server push, without a reload
    pending = http.get(f"/sessions/{sid}/query", headers=auth("operator")).json()["query"]
    assert pending["iteration"] == budget
    r = http.post(f"/sessions/{sid}/answers", json={"iteration": budget, "choice": "a"}, headers=auth("operator"))
    assert r.status_code == 200, r.text
    page.wait_for_selector("#revised", timeout=60_000)
    status = http.get(f"/sessions/{sid}", headers=auth("operator")).json()
    assert status["iteration"] == budget and status["done"]
    revision = http.get(f"/sessions/{sid}/revised-spec", headers=auth("operator")).json()
    cells = {
        row.get_attribute("data-constraint"): row.locator("td").nth(2).text_content()
        for row in page.locator("#revised tr[data-constraint]").all()
    }
    for c in revision["constraints"]:  # the page shows the revision's weights, none for rules kept hard unasked
        shown = cells[c["label"]]
        assert shown == "–" if c["weight"] is None else float(shown) == pytest.approx(c["weight"], abs=1e-3)
    assert page.locator("#ratios tr").count() == 3
    assert page.locator("#task-changes tr").count() == 3
    assert page.locator("#accept").count() == 0  # operators do not accept specifications
    page.screenshot(path=str(ARTIFACTS / "result-view.png"))

    manager = page_for("fleet-manager")
    manager.click("nav [data-view=sessions]")
    manager.click(f"#session-list [data-session='{sid}'] button")
    manager.click("#accept")
    manager.wait_for_function("document.querySelector('#accepted').textContent.includes('learn version 2')")
    assert terminal.latest("learn")["weights"] == pytest.approx(revision["weights"])

    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not any(
        x["robot_id"] == "robot-2" and x["spec_version"] == 2 for x in robot_lines(terminal.record)
    ):
        time.sleep(0.2)
    got = [x for x in robot_lines(terminal.record) if x["robot_id"] == "robot-2" and x["spec_version"] == 2]
    assert got, "robot-2 never received a path on the accepted version"
    planned = http.post(
        "/plan", json={"spec_id": "learn", "version": 2, "tasks": [task]}, headers=auth("operator")
    ).json()
    assert got[-1]["duration_s"] == pytest.approx(planned["paths"][0]["travel_time"])
    viewer.wait_for_function(
        "document.querySelector('tr[data-robot=robot-2] .spec-version')?.textContent === 'learn v2'"
    )  # the robots view followed live
    if os.environ.get("PREFLEET_SCREENSHOTS"):
        shutil.copy(ARTIFACTS / "query-view.png", Path(os.environ["PREFLEET_SCREENSHOTS"]) / "query-view.png")
        shutil.copy(ARTIFACTS / "result-view.png", Path(os.environ["PREFLEET_SCREENSHOTS"]) / "result-view.png")


def test_the_result_view_of_a_probabilistic_session_shows_the_posterior(terminal: Terminal, page_for: Any) -> None:
    terminal.new_spec("bayes")
    http = terminal.http
    body = {"spec_id": "bayes", "strategy": "merr", "tasks": [{"from": "dock-1", "to": "rack-3b"}], "budget": 3}
    r = http.post("/sessions", json=body, headers=auth("operator"))
    assert r.status_code == 201, r.text
    sid = r.json()["session_id"]
    while True:
        q = http.get(f"/sessions/{sid}/query", headers=auth("operator")).json()
        if q["done"] or q["query"] is None:
            break
        it = q["query"]["iteration"]
        a = http.post(f"/sessions/{sid}/answers", json={"iteration": it, "choice": "b"}, headers=auth("operator"))
        assert a.status_code == 200, a.text
    page = page_for("operator")
    page.click(f"#session-list [data-session='{sid}'] button")
    page.wait_for_selector("#revised")
    assert "merr on bayes v1" in page.text_content("#panel")
    assert page.locator("#revised th").nth(3).text_content() == "posterior sd"
    sds = [row.locator("td").nth(3).text_content() for row in page.locator("#revised tr[data-constraint]").all()]
    assert sds and all(sd.startswith("± ") for sd in sds)
    assert page.locator("#regions tr").count() >= 2  # a header and at least one likely path
