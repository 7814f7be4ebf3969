"""The page against replies and pushes that overtake each other, in a real browser. A service
announces what a request did before it replies, so the push of a save or an answer may reach the
page before the reply or while the page is still showing the result; and a view's data may come
after the user has gone on to another view. The page neither takes its own version for someone
else's, nor loads it twice, nor drops what the user does on the next query meanwhile, nor draws a
view that was left over the one shown.

Each race is made certain: the test holds the reply (or the push) until the other has arrived.
"""

from __future__ import annotations

from typing import Any

import pytest

from tests.integration.terminal_support import Pages, Terminal, auth, draw_rule, needs_browser, screen
from tests.integration.test_terminal_corrections import avoided_area
from tests.integration.test_unified_sessions import ok

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser

# The page's spec announcements, recorded. While `holding`, a save to `at` gets its reply once its
# announcement is in, and the announcement is held back until the page next asks for `at`'s
# history (the saved version loading): then it is handed on. `asked` counts those asks.
WATCH_SPECS = """(() => {
  const app = window.prefleet;
  const on = app.onEvent.bind(app);
  const t = (window.specNotes = { seen: [], holding: false, held: [], waiters: [], at: null, asked: 0 });
  app.onEvent = (kind, body) => {
    if (kind !== "spec") return on(kind, body);
    t.seen.push(body.version);
    if (t.holding) t.held.push(body);
    else on(kind, body);
    for (const wake of t.waiters.splice(0)) wake();
  };
  const fetch = window.fetch;
  window.fetch = (url, opts) => {
    const reply = fetch(url, opts);
    if (String(url) !== t.at) return reply;
    if ((opts?.method ?? "GET") === "POST") {
      if (!t.holding) return reply;
      const n = t.seen.length;
      return reply.then((r) => (t.seen.length > n ? r : new Promise((done) => t.waiters.push(() => done(r)))));
    }
    t.asked += 1;
    if (t.holding) {
      t.holding = false;
      for (const body of t.held.splice(0)) on("spec", body);
    }
    return reply;
  };
})()"""


def saved(page: Any, spec_id: str, version: int) -> None:
    page.wait_for_function(f"document.querySelector('#notice').textContent === 'Saved {spec_id} version {version}.'")


def test_the_announcement_of_the_pages_own_save_is_neither_someone_elses_nor_loaded_twice(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("own")
    page = page_for("fleet-manager", "/ui/specs/own")
    page.wait_for_function("window.prefleet?.views?.rules?.spec?.spec_id === 'own'")
    page.evaluate(WATCH_SPECS)

    # the announcement first, the reply after it
    replies: list[tuple[Any, Any]] = []
    page.route(
        "**/specs/own/versions",
        lambda route: replies.append((route, route.fetch())) if route.request.method == "POST" else route.fallback(),
    )
    draw_rule(page, "avoid_zone", [(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)])
    page.click("#save-spec")
    page.wait_for_function("window.specNotes.seen.includes(2)")  # version 2 is stored and announced
    assert page.locator("#behind-banner").count() == 0  # "version 2 was saved meanwhile", before
    assert "meanwhile" not in (page.text_content("#notice") or "")
    route, reply = replies.pop()
    route.fulfill(response=reply)
    saved(page, "own", 2)
    assert page.locator("#behind-banner").count() == 0 and page.locator("#error:not([hidden])").count() == 0
    page.unroute("**/specs/own/versions")

    # the reply first, the announcement while the saved version loads: it is loaded once
    page.evaluate("Object.assign(window.specNotes, {holding: true, at: '/specs/own/versions', asked: 0})")
    draw_rule(page, "avoid_zone", [(10.0, 3.0), (13.0, 3.0), (13.0, 6.0), (10.0, 6.0)])
    page.click("#save-spec")
    saved(page, "own", 3)
    assert page.evaluate("window.specNotes.seen") == [2, 3]
    assert page.evaluate("window.specNotes.asked") == 1  # twice, before: the save's own load and the announcement's
    assert page.evaluate("window.prefleet.views.rules.spec.version") == 3
    assert terminal.latest("own")["version"] == 3


def test_the_next_query_shown_by_push_before_the_reply_can_be_answered_and_the_correction_was_sent(
    terminal: Terminal, page_for: Pages
) -> None:
    c, op = terminal.http, auth("operator")
    a = avoided_area(terminal, "overtaken")
    sid = a["sid"]
    page = page_for("operator", path=f"/ui/sessions/{sid}")
    page.wait_for_selector("#correct")
    replies: list[tuple[Any, Any]] = []
    page.route("**/answers", lambda route: replies.append((route, route.fetch())), times=1)
    page.click("#correct")
    page.mouse.click(*screen(page, *a["target"]))
    page.wait_for_selector("#fix-preview")
    page.locator("#map").press("Enter")  # sends the correction; its reply is held
    page.wait_for_function(
        "document.querySelector('#query-task')?.textContent.startsWith('Iteration 2:')", timeout=120_000
    )  # by push
    assert "not sent" not in (page.text_content("#notice") or "")  # "your correction was not sent", before
    page.click("#prefer-b")  # the next query, answered at once (the click did nothing, before)
    route, reply = replies.pop()
    route.fulfill(response=reply)
    page.wait_for_function("window.prefleet?.views?.sessions?.status.iteration === 2", timeout=120_000)
    s = ok(c.get(f"/sessions/{sid}", headers=op))
    assert s["iteration"] == 2 and s["corrections"] == [1]
    assert page.locator("#error:not([hidden])").count() == 0


def test_a_view_left_before_it_is_drawn_does_not_draw_over_the_next_one(terminal: Terminal, page_for: Pages) -> None:
    terminal.new_spec("slow")
    page = page_for("fleet-manager", "/ui/sessions")
    page.evaluate(
        """(() => { const v = window.prefleet.views.rules; const load = v.load.bind(v); window.rulesLoads = 0;
        v.load = async (...a) => { try { return await load(...a); } finally { window.rulesLoads += 1; } }; })()"""
    )
    held: list[Any] = []
    page.route("**/specs/slow/versions", held.append, times=1)
    with page.expect_request(lambda r: r.url.endswith("/specs/slow/versions")):
        page.evaluate("void window.prefleet.navigate('/ui/specs/slow')")  # Map & rules, its history held
    page.click("nav [data-view=sessions]")  # gone on before it was drawn
    page.wait_for_function("window.prefleet?.views?.sessions?.listed !== null")
    assert held, "the history of slow was not held"
    held.pop().fallback()
    page.wait_for_function("window.rulesLoads === 1")
    assert page.url.endswith("/ui/sessions") and page.locator("#session-spec").count() == 1
    assert page.locator("#spec-pick").count() == 0  # Map & rules drew over the sessions, before
    assert page.evaluate("window.prefleet.map.tool") is None  # and the map took its edit tool
