"""Several people on one session in real browsers, and a fleet that is slow to answer: two operators
answering the same session while a fleet manager watches, moves it to a new version and accepts it
(each is told what the others did); a press on a query being replaced, a key held down, a double
click and a second press while a request is on its way (each answers once, the query shown); the
session page by keyboard alone and on a phone. One fleet for the module."""

from __future__ import annotations

import json
from typing import Any

import pytest

from tests.integration.terminal_support import (
    Pages,
    Terminal,
    accessible,
    auth,
    click_world,
    count_sends,
    drag_world,
    held,
    needs_browser,
    overflowing,
    release,
)
from tests.integration.test_terminal_corrections import avoided_area
from tests.integration.test_terminal_sessions import tab_to
from tests.integration.test_unified_sessions import ok

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser
TASKS = [{"from": "dock-1", "to": "rack-3b"}, {"from": "dock-4", "to": "rack-2a"}]


def start(terminal: Terminal, spec_id: str, budget: int = 6, tasks: list[dict[str, str]] = TASKS) -> str:
    terminal.new_spec(spec_id)
    body = {"spec_id": spec_id, "strategy": "deterministic", "tasks": tasks, "budget": budget}
    return str(ok(terminal.http.post("/sessions", json=body, headers=auth("operator")), 201)["session_id"])


def shows_query(page: Any, n: int) -> None:
    page.wait_for_function(
        f"document.querySelector('#query-task')?.textContent.startsWith('Iteration {n}:')", timeout=120_000
    )


def notice(page: Any) -> str:
    return str(page.evaluate("(n => n.hidden ? '' : n.textContent)(document.querySelector('#notice'))"))


def new_version(terminal: Terminal, spec_id: str) -> int:
    """Someone saves the next version of ``spec_id`` in Map & rules (one rule renamed)."""
    latest = terminal.latest(spec_id)
    geo = json.loads(json.dumps(latest["geojson"]))
    geo["features"][0]["properties"]["name"] = "Renamed meanwhile"
    body = {"base_version": latest["version"], "geojson": geo, "message": "renamed"}
    written = terminal.http.post(f"/specs/{spec_id}/versions", json=body, headers=auth("fleet-manager"))
    return int(ok(written, 201)["version"])


def test_two_operators_and_a_fleet_manager_are_told_what_the_others_did(terminal: Terminal, page_for: Pages) -> None:
    sid = start(terminal, "together", budget=2)
    ann = page_for("operator", f"/ui/sessions/{sid}")
    bob = page_for("admin", f"/ui/sessions/{sid}")
    boss = page_for("fleet-manager", f"/ui/sessions/{sid}")
    for page in (ann, bob, boss):
        shows_query(page, 1)
    bob.click("#path-b .candidate-pick")  # Bob looks at path B of query 1
    assert bob.get_attribute("#path-b .candidate-pick", "aria-pressed") == "true"

    ann.click("#prefer-a")
    ann.wait_for_function("document.querySelector('#notice').textContent === 'Answer to iteration 1 recorded.'")
    for page in (bob, boss):  # the query changed under their eyes: they are told (it changed without a word, before)
        shows_query(page, 2)
        assert notice(page) == "Iteration 1 was answered elsewhere. This is iteration 2."
    # nothing is picked in the new query yet: path B of query 1 stayed picked, before
    assert bob.get_attribute("#path-a .candidate-pick", "aria-pressed") == "true"
    assert "Correct path A (C)" in bob.text_content("#correct")

    # the fleet manager moves the session to a version saved meanwhile
    v2 = new_version(terminal, "together")
    boss.wait_for_selector("#modify-go")
    boss.click("#modify-go")
    for page in (ann, bob):
        page.wait_for_function(f"window.prefleet.views.sessions.status.spec_version === {v2}", timeout=120_000)
        moved = f"The session was moved to together version {v2} elsewhere; every answer is kept"
        assert notice(page) == f"{moved} and iteration 2 was planned again."
    # the manager's own words stay: the push of the manager's own change is not news from elsewhere
    boss.wait_for_function(
        "window.prefleet.views.sessions.heard?.what === 'modified' && !window.prefleet.views.sessions.busy"
    )
    assert notice(boss) == f"The session continues under together version {v2}; every answer is kept."

    # Bob answers the last query; Ann and the manager see the result, and the manager accepts it
    shows_query(bob, 2)
    bob.locator("body").press("a")
    bob.wait_for_selector("#learned", timeout=120_000)
    assert ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["done"]
    for page in (ann, boss):
        page.wait_for_selector("#learned", timeout=120_000)
        assert notice(page) == "Iteration 2 was answered elsewhere. The session is done: here is its result."
    boss.click("#accept")
    boss.wait_for_selector("#accept-confirm")
    boss.click("#accept-confirm")
    boss.wait_for_selector("#accepted")
    v3 = terminal.latest("together")["version"]
    assert v3 == v2 + 1
    said = f"The result was accepted elsewhere: together version {v3}."
    ann.wait_for_function(f"document.querySelector('#notice').textContent === {json.dumps(said)}")
    # every role is told by whom it was accepted (the session's own `accepted`)
    assert ann.text_content("#accepted").startswith(f"Accepted: together version {v3}, by dev-fleet-manager")
    boss.wait_for_function("window.prefleet.views.sessions.heard?.what === 'accepted'")
    assert "accepted elsewhere" not in notice(boss)  # the manager's own acceptance


def test_an_operator_is_told_when_the_other_answers_with_a_correction(terminal: Terminal, page_for: Pages) -> None:
    sid = start(terminal, "corrected")
    q = ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["pending"]
    page = page_for("operator", f"/ui/sessions/{sid}")
    shows_query(page, 1)
    fix = {"iteration": 1, "correction": {"via": [list(detour(terminal, sid, q))]}}
    ok(terminal.http.post(f"/sessions/{sid}/answers", json=fix, headers=auth("admin")))
    shows_query(page, 2)
    assert notice(page) == "Iteration 1 was answered elsewhere, with a correction. This is iteration 2."


def test_a_press_answers_the_query_on_the_screen_not_the_next_one_still_being_drawn(
    terminal: Terminal, page_for: Pages
) -> None:
    sid = start(terminal, "shown")
    page = page_for("operator", f"/ui/sessions/{sid}")
    shows_query(page, 1)
    # drawing a query for an operator asks for the spec's latest version first (may it move to a newer one?)
    versions = "**/specs/shown"
    routes = held(page, versions, method="GET")
    with page.expect_request(versions):
        ok(terminal.http.post(f"/sessions/{sid}/answers", json={"iteration": 1, "choice": "a"}, headers=auth("admin")))
    assert page.text_content("#query-task").startswith("Iteration 1:")  # query 2 came, and is not drawn yet
    with page.expect_request("**/answers") as sent:
        page.click("#prefer-b")
    # the press answered query 1, on the screen; it answered query 2, not shown yet, before
    assert sent.value.post_data_json["iteration"] == 1
    page.wait_for_selector("#error:not([hidden])")
    assert "Iteration 1 of session" in page.text_content("#error-text") and "answered 'a' already" in page.text_content(
        "#error-text"
    )
    release(page, versions, routes)
    shows_query(page, 2)
    assert ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["iteration"] == 1


def test_a_key_held_down_and_a_double_click_answer_one_query_each(terminal: Terminal, page_for: Pages) -> None:
    sid = start(terminal, "held")
    page = page_for("operator", f"/ui/sessions/{sid}")
    shows_query(page, 1)
    sent = count_sends(page, "POST", "/answers")
    page.evaluate("document.activeElement.blur()")
    page.keyboard.down("a")
    shows_query(page, 2)
    page.keyboard.down("a")  # still held: the key repeats
    assert page.evaluate(sent) == 1  # the repeat answered query 2, before
    page.keyboard.up("a")
    page.click("#prefer-b")  # the first click of a double click answers query 2 ...
    page.wait_for_function("document.querySelector('#notice').textContent === 'Answer to iteration 2 recorded.'")
    shows_query(page, 3)
    box = page.locator("#prefer-b").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down(click_count=2)  # ... and its second click lands on query 3, drawn meanwhile
    page.mouse.up(click_count=2)
    assert page.evaluate(sent) == 2  # it answered query 3, before
    assert ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["iteration"] == 2


def test_a_slow_answer_says_so_and_further_presses_send_nothing(terminal: Terminal, page_for: Pages) -> None:
    sid = start(terminal, "slow")
    page = page_for("operator", f"/ui/sessions/{sid}")
    shows_query(page, 1)
    sent = count_sends(page, "POST", "/answers")
    routes = held(page, "**/answers")  # the learner is busy planning: the answer takes its time
    page.focus("#prefer-a")
    page.keyboard.press("Enter")
    page.wait_for_function(
        "document.querySelector('#notice').textContent.startsWith('Sending the answer to iteration 1 (prefer A)')"
    )
    assert page.text_content("#prefer-a") == "Sending…" and page.get_attribute("#prefer-a", "aria-busy") == "true"
    disabled = page.eval_on_selector_all(".answer", "bs => bs.map(b => b.getAttribute('aria-disabled'))")
    assert disabled == ["true"] * 4
    assert page.evaluate("document.activeElement.id") == "prefer-a"  # a disabled button dropped the focus, before
    page.keyboard.press("Enter")
    page.keyboard.press("b")
    page.locator("#same").click(force=True)
    assert page.evaluate(sent) == 1
    release(page, "**/answers", routes)
    page.wait_for_function("document.querySelector('#notice').textContent === 'Answer to iteration 1 recorded.'")
    shows_query(page, 2)
    assert page.evaluate("document.activeElement.id") == "query-task"
    assert ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["iteration"] == 1


@pytest.mark.parametrize("size", [(1400, 860), (390, 844)])
def test_a_session_by_keyboard_alone_keeps_the_focus_on_what_is_asked(
    terminal: Terminal, page_for: Pages, size: tuple[int, int]
) -> None:
    sid = start(terminal, f"keyboard-{size[0]}")
    page = page_for("operator", f"/ui/sessions/{sid}", viewport=size)
    shows_query(page, 1)
    tab_to(page, "#path-b .candidate-pick")
    page.keyboard.press("Enter")  # pick path B: its rules are lit, and the focus stays (it fell to the page, before)
    page.wait_for_function("document.querySelector('#path-b .candidate-pick').getAttribute('aria-pressed') === 'true'")
    assert page.evaluate("document.activeElement.matches('#path-b .candidate-pick')")
    for _ in range(20):  # back to the answers, above the paths
        page.keyboard.press("Shift+Tab")
        if page.evaluate("document.activeElement.id") == "prefer-b":
            break
    page.keyboard.press("Enter")
    shows_query(page, 2)
    # the focus is on the new question (a screen reader reads it); it fell to the page's top, before
    assert page.evaluate("document.activeElement.id") == "query-task"
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.id") == "prefer-a"
    page.keyboard.press("Space")
    shows_query(page, 3)
    assert page.evaluate("document.activeElement.id") == "query-task"
    # the question is a heading; the answers a group named by it, each with its key
    assert page.evaluate("document.querySelector('#query-task').tagName") == "H3"
    assert page.get_attribute(".answers", "role") == "group"
    assert page.get_attribute(".answers", "aria-labelledby") == "query-task"
    assert page.get_attribute("#prefer-a", "aria-keyshortcuts") == "A"
    if size[0] < 500:  # on a phone: nothing runs off the side, the answers are reachable
        assert overflowing(page) == []
        assert page.evaluate("document.documentElement.scrollWidth") <= size[0]
        page.locator("#prefer-a").scroll_into_view_if_needed()
        box = page.locator("#prefer-a").bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= size[0]
    accessible(page, f"a query by keyboard at {size[0]} px")


def test_double_presses_start_one_session_save_one_version_and_decide_one_proposal(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("twice")
    page = page_for("operator")
    page.select_option("#session-spec", "twice")
    page.wait_for_function("window.prefleet.views.sessions.listed === 'twice'")
    page.click("#add-task")
    started = count_sends(page, "POST", "/sessions")
    routes = held(page, "**/sessions")
    page.focus("#start-session")
    page.keyboard.press("Enter")
    page.keyboard.press("Enter")  # a second session was started, before
    assert page.evaluate(started) == 1
    assert page.text_content("#start-session") == "Starting…"
    release(page, "**/sessions", routes)
    page.wait_for_selector("#path-a", timeout=120_000)
    listed = ok(terminal.http.get("/sessions", headers=auth("viewer")))
    assert [s["spec_id"] for s in listed].count("twice") == 1

    manager = page_for("fleet-manager", "/ui/specs/twice")
    manager.wait_for_function("window.prefleet.views.rules.spec?.spec_id === 'twice'")
    first = str(terminal.latest("twice")["geojson"]["features"][0]["id"])
    manager.click(f"li.rule[data-rule='{first}'] .rule-pick")
    manager.fill("#prop-name", "Renamed once")
    manager.press("#prop-name", "Tab")
    saved = count_sends(manager, "POST", "/specs/twice/versions")
    manager.focus("#save-spec")
    manager.keyboard.press("Enter")
    manager.keyboard.press("Enter")  # refused as based on an old version, 'someone changed this meanwhile', before
    assert manager.evaluate(saved) == 1
    manager.wait_for_function("document.querySelector('#notice').textContent.includes('Saved twice version 2')")
    assert manager.is_hidden("#error") and terminal.latest("twice")["version"] == 2

    a = avoided_area(terminal, "decided-once")
    fix = {"iteration": a["q"]["iteration"], "correction": {"via": [list(a["target"])]}}
    corrected = terminal.http.post(f"/sessions/{a['sid']}/answers", json=fix, headers=auth("operator"))
    [proposal] = ok(corrected)["proposals"]
    n = proposal["proposal_id"]
    manager.goto(f"{terminal.url}/ui/sessions/{a['sid']}")
    manager.wait_for_selector(".proposal-accept")
    operator = page_for("operator", f"/ui/sessions/{a['sid']}")  # watching the manager decide
    operator.wait_for_selector("#proposals")
    decided = count_sends(manager, "POST", f"/proposals/{n}")
    routes = held(manager, f"**/proposals/{n}")
    manager.focus(".proposal-accept")
    manager.keyboard.press("Enter")
    manager.focus(".proposal-reject")
    manager.keyboard.press("Enter")  # both were sent, before
    assert manager.evaluate(decided) == 1
    assert manager.get_attribute(".proposal-reject", "aria-disabled") == "true"
    release(manager, f"**/proposals/{n}", routes)
    manager.wait_for_function("window.prefleet.views.sessions.status.spec_version === 2", timeout=120_000)
    s = ok(terminal.http.get(f"/sessions/{a['sid']}", headers=auth("viewer")))
    assert s["proposals"][0]["status"] == "accepted"
    operator.wait_for_function("window.prefleet.views.sessions.status.spec_version === 2", timeout=120_000)
    said = f"Proposed rule {n} was accepted elsewhere: the session continues under decided-once version 2."
    assert notice(operator) == said


def detour(terminal: Terminal, sid: str, q: dict[str, Any]) -> tuple[float, float]:
    """A point off path A of query ``q`` that a correction may pass (its preview is planned)."""
    poses = q["a"]["poses"]
    for k in (len(poses) // 2, len(poses) // 3, 2 * len(poses) // 3):
        for dx, dy in ((0, 2), (2, 0), (0, -2), (-2, 0), (0, 3), (3, 0), (0, -3), (-3, 0)):
            via = [poses[k][0] + dx, poses[k][1] + dy]
            body = {"iteration": q["iteration"], "correction": {"via": [via]}}
            r = terminal.http.post(f"/sessions/{sid}/corrections/preview", json=body, headers=auth("operator"))
            if r.status_code == 200:
                return via[0], via[1]
    raise AssertionError("no point off path A can be passed")


def test_a_correction_being_drawn_when_the_manager_moves_the_session_on(terminal: Terminal, page_for: Pages) -> None:
    sid = start(terminal, "moved", tasks=TASKS[:1])
    q = ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["pending"]
    page = page_for("operator", f"/ui/sessions/{sid}")
    page.wait_for_selector("#correct")
    page.click("#correct")
    click_world(page, [detour(terminal, sid, q)], close=False)
    page.wait_for_selector("#fix-preview", timeout=120_000)
    v2 = new_version(terminal, "moved")
    ok(terminal.http.post(f"/sessions/{sid}/modifications", json={"spec_version": v2}, headers=auth("fleet-manager")))
    page.wait_for_function(f"window.prefleet.views.sessions.status.spec_version === {v2}", timeout=120_000)
    # the preview was planned on version 1: it stayed as if nothing had happened (and when the query
    # moved to another task, sending it was refused with 'edges: expected a path from the start of task')
    said = (
        f"The session now runs on moved version {v2}: path A of iteration 1 was planned again. "
        "Your correction (1 via-point) is kept and previewed again."
    )
    assert notice(page) == said
    previewed = f"(f => f?.version === {v2} && f.preview !== null)(window.prefleet.views.sessions.fix)"
    page.wait_for_function(previewed, timeout=120_000)
    page.locator("#map").press("Enter")
    page.wait_for_function("window.prefleet.views.sessions.status.iteration === 1", timeout=120_000)
    s = ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))
    assert s["corrections"] == [1] and s["spec_version"] == v2

    # a move that leaves nothing to ask ends the session: the correction being drawn is said lost
    a = avoided_area(terminal, "moved-done")
    page.goto(f"{terminal.url}/ui/sessions/{a['sid']}")
    page.wait_for_selector("#correct")
    page.click("#correct")
    drag_world(page, a["grab"], a["target"])
    page.wait_for_selector("#fix-preview", timeout=120_000)
    v2 = new_version(terminal, "moved-done")
    modify = {"spec_version": v2}
    done = ok(terminal.http.post(f"/sessions/{a['sid']}/modifications", json=modify, headers=auth("fleet-manager")))
    assert done["done"] and done["pending"] is None
    page.wait_for_selector("#learned", timeout=120_000)
    moved = f"The session was moved to moved-done version {v2} elsewhere; every answer is kept."
    assert notice(page) == f"{moved} The session is done: your correction (1 via-point) was not sent."
    assert page.evaluate("window.prefleet.views.sessions.fix") is None


def test_only_roles_that_may_assign_robots_are_offered_a_robot_for_a_task(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("robot-field")
    for role, offered in (("operator", False), ("fleet-manager", True)):
        page = page_for(role, "/ui/sessions")
        page.select_option("#session-spec", "robot-field")
        page.wait_for_function("window.prefleet.views.sessions.listed === 'robot-field'")
        page.click("#add-task")
        page.wait_for_selector(".task-row")
        # an operator typing a robot there had the start refused: 'Your role may not do this', before
        assert (page.locator(".task-robot").count() == 1) == offered, role
