"""Sessions in a real browser: queries answered by mouse and keys, the result in words, accept with
a preview and a confirmation, the diff naming the learned weights, URLs that survive Back and
reload, and the whole flow by keyboard only. One fleet for the module."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path
from typing import Any

import pytest

from tests.integration.conftest import wait_for
from tests.integration.terminal_support import (
    ARTIFACTS,
    Pages,
    Terminal,
    accessible,
    auth,
    needs_browser,
    shot,
)

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser


def wait_iteration(page: Any, n: int, budget: int) -> None:
    page.wait_for_function(
        f"document.querySelector('#progress')?.textContent.startsWith('Iteration {n} of {budget}')", timeout=120_000
    )


def numbered_queries(page: Any) -> list[str]:
    """Where the panel and the notice line number a query ("query 3") instead of saying its iteration."""
    text = page.evaluate("document.querySelector('aside').innerText")
    return re.findall(r"\bquer(?:y|ies) \d+", text, flags=re.IGNORECASE)


def robot_lines(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_answers_result_in_words_accept_with_preview_diff_of_weights_back_and_reload(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("learn")
    http = terminal.http
    task = {"from": "dock-1", "to": "rack-3b"}
    r = http.put(
        "/fleet/assignments",
        json={
            "assignments": [
                {"robot_id": "robot-2", "spec_id": "learn", "task": task},
                {"robot_id": "robot-3", "spec_id": "learn", "task": {"from": "charger-1", "to": "charger-2"}},
            ]
        },
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 200, r.text
    viewer = page_for("viewer")
    viewer.wait_for_selector("tr[data-robot=robot-2] .spec-version")
    assert viewer.text_content("tr[data-robot=robot-2] .spec-version") == "learn v1"
    accessible(viewer, "Robots")

    page = page_for("operator")
    page.select_option("#session-spec", "learn")
    page.wait_for_function("window.prefleet?.views?.sessions?.listed === 'learn'")  # drawn: typing now stays
    budget = 6
    page.select_option("#session-strategy", "deterministic:vertexSearch")
    page.fill("#session-budget", str(budget))
    for _ in range(2):
        page.click("#add-task")  # adding a task keeps the strategy and K
    assert page.input_value("#session-strategy") == "deterministic:vertexSearch"
    assert page.input_value("#session-budget") == str(budget)
    page.locator(".task-from").nth(0).select_option("dock-1")
    page.locator(".task-to").nth(0).select_option("rack-3b")
    page.locator(".task-from").nth(1).select_option("dock-4")
    page.locator(".task-to").nth(1).select_option("rack-2a")
    accessible(page, "Sessions")
    page.click("#start-session")
    page.wait_for_selector("#path-a", timeout=120_000)
    wait_iteration(page, 1, budget)
    sid = page.evaluate("window.prefleet.views.sessions.sessionId")
    assert page.url.endswith(f"/ui/sessions/{sid}")
    status = http.get(f"/sessions/{sid}", headers=auth("operator")).json()
    assert status["params"]["policy"] == "vertexSearch" and status["budget"] == budget
    # the rules a path breaks are named and lit on the map; both paths are drawn, B dashed and aside
    page.click("#path-b")
    lit = page.evaluate("[...window.prefleet.map.highlight.rules]")
    labels = [li.get_attribute("data-constraint") for li in page.locator("#path-b .violations li").all()]
    assert sorted(lit) == sorted({v.rsplit("/", 1)[0].split("/lane")[0] for v in labels})
    names = {c["label"]: c["rule_name"] for c in status["constraints"]}
    for li, label in zip(page.locator("#path-b .violations li").all(), labels, strict=True):
        assert li.text_content().startswith(f"{names[label]}: ")
    paths = page.evaluate("window.prefleet.map.layers.paths.map(p => [Boolean(p.dash), p.offset || 0])")
    assert paths == [[False, 0], [True, 4]]
    accessible(page, "a query")
    shot(page, "query-view.png")

    answers = [("mouse", "#prefer-b"), ("mouse", "#prefer-a"), ("keyboard", "b"), ("mouse", "#same"), ("keyboard", "a")]
    for i, (how, what) in enumerate(answers, start=1):
        wait_iteration(page, i, budget)
        if how == "mouse":
            page.click(what)
        else:
            page.locator("body").press(what)
        wait_iteration(page, i + 1, budget)
    # the last answer comes from another client; the page follows by server push
    r = http.post(f"/sessions/{sid}/answers", json={"iteration": budget, "choice": "a"}, headers=auth("operator"))
    assert r.status_code == 200, r.text
    page.wait_for_selector("#learned", timeout=120_000)
    status = http.get(f"/sessions/{sid}", headers=auth("operator")).json()
    assert status["done"] and "budget spent" in page.text_content("#ended")
    rules = {f["id"] for f in terminal.latest("learn")["geojson"]["features"]}
    shown = {
        li.get_attribute("data-rule"): li.get_attribute("data-status") for li in page.locator("#learned > li").all()
    }
    assert set(shown) == rules  # one line per rule, not per constraint
    assert set(shown.values()) <= {"made soft", "learned", "kept hard", "kept"} and "kept hard" in shown.values()
    revised = http.get(f"/sessions/{sid}/revised-spec", headers=auth("operator")).json()
    bounds = {b["index"]: b for b in status["constraints"]}
    for c in revised["constraints"]:  # a lane's reward is learned where the answers bounded it or it moved
        if c["sign"] < 0 and c["status"] == "learned":
            b = bounds[c["index"]]
            narrower = c["interval"][1] - c["interval"][0] < (b["upper"] - b["lower"]) * (1 - 1e-6)
            assert narrower or c["words"].endswith("no answer bounded it alone"), c
        if c["sign"] < 0 and c["status"] == "kept":
            assert c["words"].startswith(("never asked", "asked, but no answer bounded it")), c
    assert "482779" not in page.text_content("#panel") and "e+" not in page.text_content("#learned")
    kept = page.locator("#learned > li[data-status='kept hard']").first.text_content()
    assert "never asked" in kept
    assert page.locator("#task-changes tr").count() == 3 and page.locator("#accept").count() == 0
    accessible(page, "a result")
    shot(page, "result-view.png")

    manager = page_for("fleet-manager", f"/ui/sessions/{sid}")  # a session's URL opens it after logging in
    manager.wait_for_selector("#learned")
    assert manager.locator("#accept-block").bounding_box()["y"] < manager.locator("#learned").bounding_box()["y"]
    revised = http.get(f"/sessions/{sid}/revised-spec", headers=auth("operator")).json()["weights"]
    manager.click("#accept")
    manager.wait_for_selector("#accept-preview tr[data-robot=robot-2]")
    preview = manager.locator("#accept-preview tr[data-robot=robot-2] td").all_text_contents()
    assert preview[1] == "dock-1->rack-3b" and preview[2].endswith(" s") and preview[3].endswith(" s")
    assert terminal.latest("learn")["version"] == 1  # the preview writes nothing
    # the preview says which robots' paths change and which keep theirs, as the server planned them
    planned = http.get(f"/sessions/{sid}/accept-preview", headers=auth("fleet-manager")).json()["robots"]
    moved = [r["robot_id"] for r in planned if r["changed"]]
    kept = [r["robot_id"] for r in planned if not r["changed"]]
    assert {r["robot_id"] for r in planned} == {"robot-2", "robot-3"} and kept, planned
    said = manager.text_content("#accept-said")
    assert said.startswith(f"{len(moved)} of the 2 robots") and "others keep theirs" in said, said
    for robot in kept:
        assert manager.locator(f"#accept-preview tr[data-robot={robot}] td").nth(4).text_content() == "unchanged"
    for robot in moved:
        assert manager.locator(f"#accept-preview tr[data-robot={robot}] td").nth(4).text_content() != "unchanged"
    accessible(manager, "the accept preview")
    shot(manager, "accept-preview.png")
    manager.click("#accept-confirm")
    manager.wait_for_function("document.querySelector('#accepted')?.textContent.includes('learn version 2')")
    assert manager.is_disabled("#accept")
    written = [r if w is None else w for w, r in zip(terminal.latest("learn")["weights"], revised, strict=True)]
    assert written == pytest.approx(revised)  # what the revision showed (None: kept at its written weight)

    got = wait_for(
        lambda: [x for x in robot_lines(terminal.record) if x["robot_id"] == "robot-2" and x["spec_version"] == 2],
        60,
        "robot-2's path on the accepted version",
    )
    previewed = float(preview[3].removesuffix(" s"))
    assert got[-1]["duration_s"] == pytest.approx(previewed, abs=0.06)  # what the preview said it would drive
    viewer.wait_for_function(
        "document.querySelector('tr[data-robot=robot-2] .spec-version')?.textContent === 'learn v2'"
    )

    # reload (the tab keeps its token) and Back keep the view
    manager.reload()
    manager.wait_for_selector("#accepted")
    assert manager.url.endswith(f"/ui/sessions/{sid}") and manager.is_disabled("#accept")
    manager.click("nav [data-view=rules]")
    manager.wait_for_function("location.pathname === '/ui/specs'")
    # Map & rules drawn (the URL changes before): going Back now has to draw the session again
    manager.wait_for_function("document.querySelector('#spec-pick') !== null && !document.querySelector('#accepted')")
    manager.go_back()
    manager.wait_for_selector("#accepted")
    assert manager.url.endswith(f"/ui/sessions/{sid}")

    # the accepted version's diff names the weights that changed, by rule, in words
    manager.goto(f"{terminal.url}/ui/specs/learn/v/2")
    manager.wait_for_function("window.prefleet?.views?.rules?.spec?.version === 2")
    manager.select_option("#diff-a", "1")
    manager.select_option("#diff-b", "2")
    manager.click("#diff-run")
    manager.wait_for_selector("#diff-out .weights li")
    words = manager.text_content("#diff-out .weights")
    assert "not learned (hard) →" in words and "s per" in words
    soft = [k for k, v in shown.items() if v == "made soft"]
    rule_names = {f["id"]: f["properties"].get("name") for f in terminal.latest("learn")["geojson"]["features"]}
    assert all(rule_names[k] in words for k in soft)
    assert manager.evaluate("window.prefleet.map.highlight.marks.size") > 0
    if os.environ.get("PREFLEET_SCREENSHOTS"):
        for name in ("query-view.png", "result-view.png", "accept-preview.png"):
            shutil.copy(ARTIFACTS / name, Path(os.environ["PREFLEET_SCREENSHOTS"]) / name)


def test_the_result_view_of_a_probabilistic_session_shows_the_posterior(terminal: Terminal, page_for: Pages) -> None:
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
    page = page_for("operator", f"/ui/sessions/{sid}")
    page.wait_for_selector("#revised", state="attached")
    assert "merr on bayes v1" in page.text_content("#panel")
    assert page.locator("#revised th").nth(2).text_content() == "posterior sd"
    sds = [row.locator("td").nth(2).text_content() for row in page.locator("#revised tr[data-constraint]").all()]
    assert sds and all(sd.startswith("± ") for sd in sds)
    assert page.locator("#regions tr").count() >= 2


def tab_to(page: Any, selector: str, limit: int = 120) -> None:
    """Press Tab until ``selector`` has the focus (keyboard only)."""
    for _ in range(limit):
        if page.evaluate(f"document.activeElement?.matches({json.dumps(selector)}) ?? false"):
            return
        page.keyboard.press("Tab")
    raise AssertionError(f"Tab never reached {selector}")


def walk_cursor_to(page: Any, x: float, y: float) -> None:
    """Arrow keys on the focused map until its cursor is within a step of (x, y)."""
    cx, cy = page.evaluate("window.prefleet.map.cursor")
    step = page.evaluate("window.prefleet.map.keyStep")
    for key, n in (("ArrowRight", round((x - cx) / step)), ("ArrowUp", round((y - cy) / step))):
        other = {"ArrowRight": "ArrowLeft", "ArrowUp": "ArrowDown"}[key]
        for _ in range(abs(n)):
            page.keyboard.press(key if n > 0 else other)


def test_the_result_view_says_at_once_when_the_spec_moves_on(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("moves")
    http = terminal.http
    body = {"spec_id": "moves", "tasks": [{"from": "dock-1", "to": "rack-3b"}], "budget": 1}
    r = http.post("/sessions", json=body, headers=auth("operator"))
    assert r.status_code == 201, r.text
    sid = r.json()["session_id"]
    a = http.post(f"/sessions/{sid}/answers", json={"iteration": 1, "choice": "a"}, headers=auth("operator"))
    assert a.status_code == 200 and a.json()["done"], a.text
    manager = page_for("fleet-manager", f"/ui/sessions/{sid}")
    manager.wait_for_selector("#accept:not([disabled])")  # nothing is previewed: the block offers to preview
    v1 = terminal.latest("moves")
    r = http.post(
        "/specs/moves/versions",
        json={"base_version": 1, "geojson": v1["geojson"], "message": "edited elsewhere"},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 201, r.text
    manager.wait_for_function(  # by server push, without a reload
        "document.querySelector('#accepted')?.textContent.includes('has moved on to version 2')"
    )
    assert manager.is_disabled("#accept") and "accepting would be refused" in manager.text_content("#accepted")


def test_the_whole_flow_by_keyboard_only(terminal: Terminal, page_for: Pages, browser: Any) -> None:
    terminal.new_spec("keys")
    ctx = browser.new_context(viewport={"width": 1400, "height": 860}, bypass_csp=True)  # wait_for_function evaluates
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{terminal.url}/ui/specs/keys")
    tab_to(page, "#token")
    page.keyboard.type("dev-admin-token")
    page.keyboard.press("Enter")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'keys'")
    accessible(page, "the login and rules view")
    n0 = page.evaluate("window.prefleet.views.rules.doc.features.length")
    # draw an avoid zone with the cursor, select its corner with ] and move it with Shift+arrows
    tab_to(page, "#draw-rule")
    page.keyboard.press("Enter")
    assert page.evaluate("document.activeElement.id") == "map"
    walk_cursor_to(page, 30.0, 20.0)
    for key in ("Enter", "ArrowRight", "ArrowRight", "Enter", "ArrowUp", "ArrowUp", "Enter", "ArrowLeft", "Enter"):
        page.keyboard.press(key)
    page.keyboard.press("f")
    page.wait_for_selector("[data-testid=rule-props]")
    feature = page.evaluate("window.prefleet.views.rules.doc.features.at(-1)")
    ring = feature["geometry"]["coordinates"][0][:-1]
    assert len(ring) == 4 and ring[1][0] - ring[0][0] == pytest.approx(1.0)
    page.keyboard.press("]")
    page.keyboard.press("Shift+ArrowDown")
    moved = page.evaluate("window.prefleet.views.rules.doc.features.at(-1)")["geometry"]["coordinates"][0][0]
    assert moved[1] == pytest.approx(ring[0][1] - 0.5)
    page.keyboard.press("Control+z")
    back = page.evaluate("window.prefleet.views.rules.doc.features.at(-1)")["geometry"]["coordinates"][0][0]
    assert back == ring[0]
    tab_to(page, "#save-spec")
    page.keyboard.press("Enter")
    page.wait_for_function("window.prefleet?.views?.rules?.spec.version === 2")
    assert len(terminal.latest("keys")["geojson"]["features"]) == n0 + 1

    # a session: the task's start and goal picked on the map with the cursor
    tab_to(page, "nav a[data-view=sessions]")
    page.keyboard.press("Enter")
    page.wait_for_selector("#session-spec")
    tab_to(page, "#session-spec")
    page.keyboard.type("keys")  # type-ahead picks the option
    page.wait_for_function("window.prefleet?.views?.sessions?.listed === 'keys'")  # drawn: typing now stays
    tab_to(page, "#session-budget")
    page.keyboard.press("Control+a")
    page.keyboard.type("1")  # K = 1: the confirmation of the one answer comes past K, and says so
    tab_to(page, "#add-task")
    page.keyboard.press("Enter")
    pois = {p["name"]: p for p in page.evaluate("window.prefleet.map.grid.points_of_interest")}
    for end, name in (("start", "dock-1"), ("goal", "rack-3b")):
        tab_to(page, f".pick-{end}")
        page.keyboard.press("Enter")
        assert page.evaluate("document.activeElement.id") == "map"
        walk_cursor_to(page, pois[name]["x"], pois[name]["y"])
        page.keyboard.press("Enter")
    tab_to(page, "#start-session")
    page.keyboard.press("Enter")
    page.wait_for_selector("#path-a", timeout=120_000)
    sid = page.evaluate("window.prefleet.views.sessions.sessionId")
    task = terminal.http.get(f"/sessions/{sid}", headers=auth("operator")).json()["tasks"][0]
    assert task["start"]["x"] == pytest.approx(pois["dock-1"]["x"], abs=0.3)
    assert task["goal"]["y"] == pytest.approx(pois["rack-3b"]["y"], abs=0.3)
    page.keyboard.press("b")
    page.wait_for_function(
        "document.querySelector('#progress')?.textContent.startsWith("
        "'Iteration 2: the query is asked; this one confirms a doubtful answer')",
        timeout=120_000,
    )
    assert "Asked again" in page.text_content("#query-why")  # a new path is confirmed before robots get it
    # one name for a query's number: the heading said "Query 2", the progress line "Iteration 2"
    assert page.text_content("#query-task").startswith("Iteration 2: task ")
    assert "the query of iteration 1 is asked again because" in page.text_content("#query-why")
    assert numbered_queries(page) == []
    page.keyboard.press("b")
    page.wait_for_selector("#learned", timeout=120_000)
    tab_to(page, "#accept")
    page.keyboard.press("Enter")
    page.wait_for_selector("#accept-confirm")
    assert page.evaluate("document.activeElement.id") == "accept-confirm"
    page.keyboard.press("Enter")
    page.wait_for_selector("#accepted")
    assert terminal.latest("keys")["version"] == 3
    page.goto(f"{terminal.url}/ui/sessions")
    page.wait_for_selector(f"#session-list li[data-session='{sid}']")
    listed = page.text_content(f"#session-list li[data-session='{sid}']") or ""
    assert "2 answers (K = 1, and 1 to confirm a doubtful answer)" in listed
    ctx.close()
    assert errors == []


def test_a_failed_start_and_a_refused_answer_leave_no_stale_message(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("stale-words")
    site = terminal.http.get("/specs/stale-words", headers=auth("viewer")).json()
    nothing = {"type": "FeatureCollection", "features": []}
    empty = {"spec_id": "no-rules", "map_hash": site["map_hash"], "geojson": nothing}
    assert terminal.http.post("/specs", json=empty, headers=auth("fleet-manager")).status_code == 201
    page = page_for("operator")
    page.select_option("#session-spec", "no-rules")
    page.wait_for_function("window.prefleet?.views?.sessions?.listed === 'no-rules'")
    page.click("#add-task")
    page.click("#start-session")  # nothing to learn: refused
    page.wait_for_selector("#error:not([hidden])")
    assert "at least one rule" in page.text_content("#error-text")
    assert page.is_hidden("#notice")  # "Starting the session: planning every task…" stayed, before

    page.select_option("#session-spec", "stale-words")
    page.wait_for_function("window.prefleet?.views?.sessions?.listed === 'stale-words'")
    page.fill("#session-budget", "3")
    page.click("#add-task")
    page.click("#start-session")
    page.wait_for_selector("#prefer-a", timeout=120_000)
    busy = {"error": {"code": "unavailable", "message": "no planner worker", "field": None}}
    page.route(
        "**/answers",
        lambda route: route.fulfill(status=503, headers={"Retry-After": "2"}, json=busy),
    )
    page.click("#prefer-a")
    page.wait_for_selector("#error:not([hidden])")
    assert page.text_content("#error-text") == "A fleet service is not answering right now. Retry in 2 s."
    page.unroute("**/answers")
    page.click("#prefer-a")  # the retry goes through
    wait_iteration(page, 2, 3)  # by push, maybe before the answer's own reply
    page.wait_for_function("document.querySelector('#notice').textContent === 'Answer to iteration 1 recorded.'")
    assert page.is_hidden("#error")  # the banner still said the service was not answering, before


def test_the_terminal_runs_under_its_content_security_policy(terminal: Terminal, page_for: Pages) -> None:
    """Every view, a pending query's coloured paths among them, with the gateway's policy enforced:
    nothing is refused (the page sets no style attribute, runs no inline or evaluated script)."""
    terminal.new_spec("policed")
    task = {"from": "dock-1", "to": "rack-3b"}
    fleet = {"assignments": [{"robot_id": "robot-1", "spec_id": "policed", "task": task}]}
    r = terminal.http.put("/fleet/assignments", json=fleet, headers=auth("fleet-manager"))
    assert r.status_code == 200, r.text  # the Robots view has a robot (and its coloured cell) to show
    body = {"spec_id": "policed", "tasks": [task], "budget": 2}
    r = terminal.http.post("/sessions", json=body, headers=auth("operator"))
    assert r.status_code == 201, r.text
    sid = r.json()["session_id"]
    page = page_for("fleet-manager", f"/ui/sessions/{sid}", policed=True)
    policy = page.evaluate("fetch('/ui/').then((r) => r.headers.get('content-security-policy'))")
    assert policy and "script-src 'self'" in policy  # the policy is there to be enforced
    page.wait_for_selector("#path-a .candidate-title", timeout=120_000)
    for view, ready in (
        ("/ui/robots", "tr[data-robot=robot-1]"),
        ("/ui/specs/policed", "#rule-list"),
        ("/ui/styles", "#panel h2"),
        ("/ui/sites", "#upload-form"),
    ):
        page.goto(f"{terminal.url}{view}")
        page.wait_for_selector("#main:not([hidden])")
        page.wait_for_selector(ready, state="attached", timeout=60_000)
    assert [e for e in page_for.errors if "Content Security Policy" in e] == []


def test_the_api_docs_work_offline_under_the_policy(terminal: Terminal, browser: Any) -> None:
    """``/docs`` (Swagger UI) draws every operation from the gateway alone, with the content security
    policy enforced: FastAPI's own page loaded it from a CDN (blank on a site without internet
    access) and ran an inline script, so it went without a policy."""
    ctx = browser.new_context(bypass_csp=False)
    elsewhere: list[str] = []
    refused: list[str] = []
    ctx.route(
        "**/*",
        lambda route: (
            route.continue_()
            if route.request.url.startswith(terminal.url)
            else (elsewhere.append(route.request.url), route.abort())
        ),
    )
    try:
        page = ctx.new_page()
        page.on("pageerror", lambda e: refused.append(str(e)))
        page.on("console", lambda m: refused.append(m.text) if m.type == "error" else None)
        page.goto(f"{terminal.url}/docs")
        page.wait_for_selector("#operations-sessions-answer_sessions__session_id__answers_post", timeout=60_000)
        documented = sum(len(ops) for ops in terminal.http.get("/openapi.json").json()["paths"].values())
        assert page.locator(".opblock").count() == documented
        assert elsewhere == [] and refused == [], (elsewhere, refused)
    finally:
        ctx.close()


def test_the_sessions_list_loads_a_page_at_a_time(terminal: Terminal, page_for: Pages) -> None:
    """A year of sessions came in one reply and one list; now a page, and "More sessions" for the next."""
    terminal.new_spec("paged")
    body = {"spec_id": "paged", "tasks": [{"from": "dock-1", "to": "rack-3b"}], "budget": 1}
    for _ in range(2):
        r = terminal.http.post("/sessions", json=body, headers=auth("operator"))
        assert r.status_code == 201, r.text
    every = [s["session_id"] for s in terminal.http.get("/sessions", headers=auth("viewer")).json()]
    page = page_for("viewer", "/ui/sessions")
    page.wait_for_selector("#session-list li[data-session]")
    assert page.locator("#more-sessions").count() == 0  # fewer sessions than a page
    page.evaluate("window.prefleet.views.sessions.sessionsPage = 1; window.prefleet.views.sessions.show({})")
    page.wait_for_function("document.querySelectorAll('#session-list li[data-session]').length === 1")
    for n in range(2, len(every) + 1):
        page.click("#more-sessions")
        page.wait_for_function(f"document.querySelectorAll('#session-list li[data-session]').length === {n}")
    listed = page.eval_on_selector_all("#session-list li[data-session]", "els => els.map((e) => e.dataset.session)")
    assert listed == every
    page.click("#more-sessions")  # the last page was full: the next one is empty, and the button goes
    page.wait_for_selector("#more-sessions", state="detached")
    assert page.eval_on_selector_all("#session-list li[data-session]", "els => els.length") == len(every)
    assert page_for.errors == []


def test_a_session_page_reads_the_latest_spec_version_not_its_history(terminal: Terminal, page_for: Pages) -> None:
    """A session's query and result pages read every version of its spec to learn the latest one
    (with hundreds of versions, megabytes per page view)."""
    terminal.new_spec("latest-only")
    body = {"spec_id": "latest-only", "tasks": [{"from": "dock-1", "to": "rack-3b"}], "budget": 1}
    r = terminal.http.post("/sessions", json=body, headers=auth("operator"))
    assert r.status_code == 201, r.text
    sid, iteration = r.json()["session_id"], r.json()["pending"]["iteration"]
    page = page_for("fleet-manager", "/ui/sessions")
    asked: list[str] = []
    page.on("request", lambda req: asked.append(req.url.split("?")[0]))
    page.goto(f"{terminal.url}/ui/sessions/{sid}")
    page.wait_for_selector("#path-a .candidate-title", timeout=120_000)
    answer = {"iteration": iteration, "choice": "a"}
    r = terminal.http.post(f"/sessions/{sid}/answers", json=answer, headers=auth("operator"))
    assert r.status_code == 200, r.text
    page.goto(f"{terminal.url}/ui/sessions/{sid}")
    page.wait_for_selector("#learned", timeout=120_000)
    assert f"{terminal.url}/specs/latest-only" in asked  # the latest version, read alone
    assert [u for u in asked if u.endswith("/versions")] == []
