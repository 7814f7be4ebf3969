"""The terminal while the fleet restarts under it (Chromium via Playwright, real processes): the
gateway restarting mid-session (the live event stream drops), the learner restarting, and the
gateway coming back with a token file that no longer has the page's token, and forgetting a
style learning job. The page says so, reconnects and catches up without a reload, and keeps a
half-drawn correction and unsaved rule edits. The module's gateway runs on one port with a token
file, so that it can come back there."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg
from tests.integration.conftest import free_port, open_fleet, store_site
from tests.integration.terminal_support import Pages, Terminal, accessible, auth, click_world, needs_browser
from tests.integration.test_terminal_together import detour, notice, shows_query
from tests.integration.test_unified_sessions import ok
from tests.style_example import FLOOR, demonstration_csvs

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser
TASK = {"from": "dock-1", "to": "rack-3b"}
NEW_OPERATOR_TOKEN = "operator-token-given-out-after-the-restart"


class Restartable(Terminal):
    """The module's fleet: a gateway on a fixed port with a token file, and the learner's process."""

    def __init__(self, fleet: Any, tmp: Path) -> None:
        self.fleet, self.tmp, self.port = fleet, tmp, free_port()
        self.learner = fleet.learner()
        super().__init__(fleet, self.start_gateway(DEVELOPMENT_TOKENS), tmp / "unused.jsonl")

    def start_gateway(self, tokens: dict[str, str]) -> str:
        path = self.tmp / "tokens.json"
        doc = {
            "mode": "development",
            "tokens": [{"name": f"dev-{r}", "role": r, "token": t} for r, t in tokens.items()],
        }
        path.write_text(json.dumps(doc), encoding="utf-8")
        return str(self.fleet.gateway(["--config", str(path)], port=self.port))

    def restart_gateway(self, tokens: dict[str, str] = DEVELOPMENT_TOKENS) -> None:
        self.fleet.kill_gateway(self.url)
        self.start_gateway(tokens)


@pytest.fixture(scope="module")
def terminal(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Restartable]:
    tmp = tmp_path_factory.mktemp("restarts")
    with open_fleet(tmp) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
        yield Restartable(fleet, tmp)


def conn(page: Any, state: str) -> str:
    """Wait for the connection line in ``state`` and return what it says."""
    page.wait_for_selector(f"#conn[data-state='{state}']:not([hidden])", timeout=90_000)
    return str(page.text_content("#conn"))


def correcting(terminal: Terminal, page_for: Pages, spec_id: str) -> tuple[str, Any]:
    """An operator's page with a correction of query 1 drawn and previewed, not sent."""
    store_site(terminal.fleet, spec_id)
    body = {"spec_id": spec_id, "strategy": "deterministic", "tasks": [TASK], "budget": 4}
    s = ok(terminal.http.post("/sessions", json=body, headers=auth("operator")), 201)
    page = page_for("operator", f"/ui/sessions/{s['session_id']}")
    page.wait_for_selector("#correct")
    page.click("#correct")
    click_world(page, [detour(terminal, s["session_id"], s["pending"])], close=False)
    page.wait_for_selector("#fix-preview", timeout=120_000)
    return str(s["session_id"]), page


def test_the_gateway_restarting_mid_correction_is_said_and_the_correction_is_kept(
    terminal: Restartable, page_for: Pages
) -> None:
    sid, page = correcting(terminal, page_for, "restart")
    terminal.fleet.kill_gateway(terminal.url)
    # said where it is seen (only a small '● reconnecting in 1 s' in the header said it, before)
    assert conn(page, "lost").startswith("The connection to the gateway is lost; reconnecting… What you have drawn")
    page.locator("#map").press("Enter")  # send it while the gateway is down
    page.wait_for_selector("#error:not([hidden])")
    said = page.text_content("#error-text")
    assert said.startswith("The gateway did not answer: the connection is lost, or it is restarting.")
    assert "Failed to fetch" not in said  # 'Cannot reach the gateway: network error (Failed to fetch)', before
    assert page.evaluate("window.prefleet.views.sessions.fix.via.length") == 1
    accessible(page, "a correction while the gateway is away")
    terminal.start_gateway(DEVELOPMENT_TOKENS)
    assert conn(page, "back") == "Connected again: the page shows the current state."
    assert page.evaluate("window.prefleet.views.sessions.fix.preview") is not None  # kept, without a reload
    page.locator("#map").press("Enter")
    page.wait_for_function("window.prefleet.views.sessions.status.iteration === 1", timeout=120_000)
    assert ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["corrections"] == [1]

    # an answer given elsewhere while the gateway was down is caught up with, without a reload
    page.click("#correct")
    q = ok(terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")))["pending"]
    click_world(page, [detour(terminal, sid, q)], close=False)
    page.wait_for_selector("#fix-preview", timeout=120_000)
    terminal.fleet.kill_gateway(terminal.url)
    conn(page, "lost")
    it = q["iteration"]
    answer = ln.SessionAnswer(session_id=sid, iteration=it, choice="a", role="operator")
    terminal.fleet.call(timeout=120)(ops.SESSION_ANSWER, answer)  # by another client, on the bus
    terminal.start_gateway(DEVELOPMENT_TOKENS)
    conn(page, "back")
    shows_query(page, it + 1)
    assert f"Iteration {it} was answered meanwhile: your correction (1 via-point) was not sent" in notice(page)


def test_unsaved_rule_edits_outlive_a_gateway_restart_and_learn_of_a_version_saved_meanwhile(
    terminal: Restartable, page_for: Pages
) -> None:
    store_site(terminal.fleet, "edited")
    page = page_for("fleet-manager", "/ui/specs/edited")
    page.wait_for_function("window.prefleet.views.rules.spec?.spec_id === 'edited'")
    v1 = terminal.latest("edited")
    first = str(v1["geojson"]["features"][0]["id"])
    page.click(f"li.rule[data-rule='{first}'] .rule-pick")
    page.fill("#prop-name", "Mine")
    page.press("#prop-name", "Tab")
    terminal.fleet.kill_gateway(terminal.url)
    conn(page, "lost")
    theirs = json.loads(json.dumps(v1["geojson"]))
    theirs["features"][1]["properties"]["name"] = "Theirs"
    update = st.SpecUpdate(spec_id="edited", base_version=1, geojson=theirs, author="ann", message="meanwhile")
    terminal.fleet.call()(ops.SPEC_UPDATE, update)  # saved while the page could not hear of it
    terminal.start_gateway(DEVELOPMENT_TOKENS)
    assert conn(page, "back") == "Connected again: the page shows the current state."
    # the page learns of version 2 (it did not, before: saving was refused as a conflict)
    page.wait_for_selector("#behind-banner")
    assert "saved version 2 meanwhile: your edits are kept" in notice(page)
    names = page.evaluate("window.prefleet.views.rules.doc.features.map(f => f.properties.name)")
    assert names[0] == "Mine" and page.evaluate("window.prefleet.views.rules.doc.edits") == 1
    page.click("#rebase")
    page.wait_for_function("document.querySelector('#notice').textContent.includes('on top of version 2')")
    page.click("#save-spec")
    page.wait_for_function("document.querySelector('#notice').textContent.includes('Saved edited version 3')")
    saved = [f["properties"].get("name") for f in terminal.latest("edited")["geojson"]["features"][:2]]
    assert saved == ["Mine", "Theirs"]


def test_the_learner_restarting_is_said_and_the_page_catches_up(terminal: Restartable, page_for: Pages) -> None:
    store_site(terminal.fleet, "learner-gone")
    body = {"spec_id": "learner-gone", "strategy": "deterministic", "tasks": [TASK], "budget": 4}
    sid = ok(terminal.http.post("/sessions", json=body, headers=auth("operator")), 201)["session_id"]
    page = page_for("operator", f"/ui/sessions/{sid}")
    shows_query(page, 1)
    terminal.fleet.kill(terminal.learner, "learner")
    # said before anyone presses a button (only an answer's 503 said 'a fleet service', before)
    assert conn(page, "service-down").startswith("The learner is not answering (it may be restarting)")
    viewer = page_for("viewer", "/ui/specs/learner-gone")  # a page opened meanwhile is told at once
    assert conn(viewer, "service-down").startswith("The learner is not answering")
    terminal.learner = terminal.fleet.learner()
    assert conn(page, "back") == "The learner is back: the page shows the current state."
    shows_query(page, 1)
    page.click("#prefer-a")
    shows_query(page, 2)
    conn(viewer, "back")


def test_a_token_the_restarted_gateway_no_longer_has_is_asked_for_again_in_place(
    terminal: Restartable, page_for: Pages
) -> None:
    _, page = correcting(terminal, page_for, "new-token")
    try:
        terminal.restart_gateway({**DEVELOPMENT_TOKENS, "operator": NEW_OPERATOR_TOKEN})
        page.wait_for_selector("#relogin[open]", timeout=90_000)  # 'refused' in the header was all, before
        assert "no longer accepts your token" in page.text_content("#conn")
        assert page.evaluate("document.activeElement.id") == "relogin-token"
        accessible(page, "the log-in-again dialog")
        for wrong, said in (
            ("not-a-token", "This token is not accepted either."),
            (DEVELOPMENT_TOKENS["viewer"], "This token is for the role viewer, not operator"),
        ):
            page.fill("#relogin-token", wrong)
            page.press("#relogin-token", "Enter")
            page.wait_for_function(
                f"document.querySelector('#relogin-error').textContent.startsWith({json.dumps(said)})"
            )
        page.fill("#relogin-token", NEW_OPERATOR_TOKEN)
        page.press("#relogin-token", "Enter")
        assert conn(page, "back") == "Logged in again: the page shows the current state."
        assert page.locator("#relogin").count() == 0
        assert page.evaluate("window.prefleet.views.sessions.fix.preview") is not None  # the correction is kept
        page.locator("#map").press("Enter")
        page.wait_for_function("window.prefleet.views.sessions.status.iteration === 1", timeout=120_000)
        page.reload()  # the tab keeps the new token
        page.wait_for_selector("#main:not([hidden])")
        assert page.evaluate("sessionStorage.getItem('prefleet-token')") == NEW_OPERATOR_TOKEN
    finally:
        terminal.restart_gateway()


def test_a_token_given_another_role_gets_that_roles_controls_without_a_reload(
    terminal: Restartable, page_for: Pages
) -> None:
    store_site(terminal.fleet, "role-change")
    body = {"spec_id": "role-change", "strategy": "deterministic", "tasks": [TASK], "budget": 4}
    s = ok(terminal.http.post("/sessions", json=body, headers=auth("operator")), 201)
    page = page_for("operator", f"/ui/sessions/{s['session_id']}")
    page.wait_for_selector("#prefer-a")
    # the gateway comes back with a token file that makes the page's operator token a viewer's
    demoted = {**DEVELOPMENT_TOKENS, "operator": NEW_OPERATOR_TOKEN, "viewer": DEVELOPMENT_TOKENS["operator"]}
    page.route("**/events", lambda route: route.abort())  # the page learns of it from a refused write alone
    try:
        terminal.restart_gateway(demoted)
        conn(page, "lost")
        page.click("#prefer-a")  # refused: 403
        said = "Your role changed from operator to viewer: the page now offers only what it may do."
        page.wait_for_function(f"document.querySelector('#notice').textContent === {json.dumps(said)}")
        # the answer buttons stayed, and every press was refused, until a reload
        assert page.locator("#prefer-a, #prefer-b, #correct").count() == 0
        assert page.text_content("#who") == "dev-viewer (viewer)" and page.is_hidden("#error")
        shows_query(page, 1)  # a viewer still sees the query
        page.unroute("**/events")
        conn(page, "back")

        # back with the operator's role: the stream's hello names it, and the buttons come back
        terminal.restart_gateway()
        said = "Your role changed from viewer to operator: the page now offers only what it may do."
        page.wait_for_function(f"document.querySelector('#notice').textContent === {json.dumps(said)}", timeout=90_000)
        page.wait_for_selector("#prefer-a")
        assert page.text_content("#who") == "dev-operator (operator)"
        accessible(page, "a role changed under the page")
        page.click("#prefer-a")
        shows_query(page, 2)
    finally:
        page.unroute("**/events")
        terminal.restart_gateway()


def test_a_style_job_is_followed_across_a_reload_and_said_forgotten_when_the_gateway_restarts(
    terminal: Restartable, page_for: Pages, tmp_path: Path
) -> None:
    floor = terminal.fleet.call()(ops.MAP_PUT, st.MapPut(map=GridMsg.of(FLOOR))).map_hash
    spec = {"spec_id": "floor", "map_hash": floor, "geojson": {"type": "FeatureCollection", "features": []}}
    ok(terminal.http.post("/specs", json=spec, headers=auth("fleet-manager")), 201)
    drives = []
    for i, text in enumerate(demonstration_csvs()):
        drives.append(tmp_path / f"drive-{i}.csv")
        drives[-1].write_text(text)
    page = page_for("fleet-manager", "/ui/styles")
    page.wait_for_selector("#demo-form")
    page.fill("#demo-type", "tugger")
    page.select_option("#demo-spec", label="floor")
    page.set_input_files("#demo-files", [str(p) for p in drives])
    page.click("#demo-form summary")
    page.fill("#demo-samples", "300")  # the 1 m neighbourhood and 300 prior samples: it runs for 10 s and more
    page.click("#demo-go")
    page.wait_for_selector("#style-jobs li[data-status='running']")
    page.reload()  # nothing on the page said a style was being learned, after a reload
    page.wait_for_selector("#style-jobs li[data-status='running']")
    assert "Learning the style of tugger from 2 drives: running since" in page.text_content("#style-jobs")
    page.fill("#demo-type", "tugger")
    page.set_input_files("#demo-files", [str(p) for p in drives])
    page.click("#demo-go")  # the gateway would refuse it: "Someone changed this meanwhile", said the page
    page.wait_for_function("document.querySelector('#demo-error').textContent.includes('is being learned already')")

    terminal.restart_gateway()  # it forgets its jobs: the page said "Internal Server Error" (SIGTERM) or nothing
    conn(page, "back")
    page.wait_for_function("document.querySelector('#notice').textContent.includes('forgot the job')")
    assert "no style was stored: learn it again" in notice(page)
    assert page.is_hidden("#style-jobs") and page.is_hidden("#error")
    assert ok(terminal.http.get("/robot-types", headers=auth("viewer"))) == []
