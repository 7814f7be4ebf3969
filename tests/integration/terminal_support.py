"""What the browser tests of the operator terminal share: one fleet per test module, Debian's
Chromium driven by Playwright, logged-in pages per role, map clicks in metres, and the
accessibility check (axe-core, vendored in ``tests/integration/vendor/axe-core``)."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from shared.contracts import ops
from shared.contracts import store as st
from tests.integration.conftest import Fleet, open_fleet, store_site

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
AXE = Path(__file__).with_name("vendor") / "axe-core" / "axe.min.js"
needs_browser = pytest.mark.skipif(not CHROMIUM.exists(), reason=f"no browser at {CHROMIUM} (Debian package chromium)")


def auth(role: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {DEVELOPMENT_TOKENS[role]}"}


class Terminal:
    """The fleet and gateway URL shared by a module's tests."""

    def __init__(self, fleet: Fleet, url: str, record: Path) -> None:
        self.fleet, self.url, self.record = fleet, url, record
        self.http = httpx.Client(base_url=url, timeout=120)

    def new_spec(self, spec_id: str) -> None:
        store_site(self.fleet, spec_id)

    def latest(self, spec_id: str) -> dict[str, Any]:
        return self.fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id=spec_id)).model_dump(mode="json")


DRIVING = ("--status-period", "0.25", "--time-scale", "4")  # the robots drive 4x real time: a path in seconds


def terminal_fleet(tmp: Path) -> Iterator[Terminal]:
    with open_fleet(tmp) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
        fleet.learner()
        record = tmp / "robots.jsonl"
        fleet.robots(3, record, DRIVING)
        yield Terminal(fleet, fleet.gateway(), record)


def chromium(playwright_api: Any) -> Iterator[Any]:
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


class Pages:
    """``pages(role, path=..., viewport=...)``: a fresh browser context logged in with that role's token."""

    def __init__(self, browser: Any, terminal: Terminal) -> None:
        self.browser, self.terminal = browser, terminal
        self.contexts: list[Any] = []
        self.errors: list[str] = []

    def __call__(
        self, role: str, path: str = "/ui/", viewport: tuple[int, int] = (1400, 860), *, policed: bool = False
    ) -> Any:
        """``policed``: the page runs under the gateway's content security policy, and what it refuses
        is an error. Otherwise Playwright bypasses the policy: its ``wait_for_function`` evaluates
        strings, which the policy refuses (a policed page is waited on with selectors only)."""
        size = {"width": viewport[0], "height": viewport[1]}
        ctx = self.browser.new_context(viewport=size, bypass_csp=not policed)
        self.contexts.append(ctx)
        page = ctx.new_page()
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.on("console", self._refused)
        page.goto(f"{self.terminal.url}{path}")
        page.fill("#token", DEVELOPMENT_TOKENS[role])
        page.click("#login-button")
        page.wait_for_selector("#main:not([hidden])")
        if not policed:
            page.wait_for_function("window.prefleet.map.grid !== null || document.querySelector('#upload-form')")
        # the event stream is open: what the test changes from now on reaches the page by push
        page.wait_for_selector("#live[data-state=live]", state="attached")
        return page

    def _refused(self, message: Any) -> None:
        """Chromium reports what the page's content security policy refused on the console."""
        if message.type == "error" and "Content Security Policy" in message.text:
            self.errors.append(message.text)

    def close(self) -> None:
        for ctx in self.contexts:
            ctx.close()
        assert self.errors == [], self.errors  # no uncaught script error, nothing the policy refused, on any page


def screen(page: Any, x: float, y: float) -> tuple[float, float]:
    """Page coordinates of the map point (x, y) in metres."""
    box = page.locator("#map").bounding_box()
    sx, sy = page.evaluate(f"window.prefleet.map.toScreen([{x}, {y}])")
    return box["x"] + sx, box["y"] + sy


def click_world(page: Any, points: list[tuple[float, float]], *, close: bool = True) -> None:
    """Click map points given in metres (the last one double-clicked to close a polygon)."""
    for k, (x, y) in enumerate(points):
        sx, sy = screen(page, x, y)
        if close and k == len(points) - 1:
            page.mouse.dblclick(sx, sy)
        else:
            page.mouse.click(sx, sy)


def drag_world(page: Any, a: tuple[float, float], b: tuple[float, float]) -> None:
    page.mouse.move(*screen(page, *a))
    page.mouse.down()
    page.mouse.move(*screen(page, *b), steps=6)
    page.mouse.up()


def open_spec(page: Any, spec_id: str) -> None:
    page.select_option("#spec-pick", spec_id)
    page.wait_for_function(f"window.prefleet?.views?.rules?.spec?.spec_id === '{spec_id}'")


def draw_rule(page: Any, kind: str, points: list[tuple[float, float]]) -> None:
    """Draw a rule; returns once it is in the document and selected (with a rule selected before,
    its properties were on the panel already, so their presence says nothing)."""
    n = page.evaluate("window.prefleet.views.rules.doc.features.length")
    page.select_option("#new-kind", kind)
    page.click("#draw-rule")
    click_world(page, points)
    drawn = f"(d => d.features.length === {n + 1} && d.selected === {n})(window.prefleet.views.rules.doc)"
    page.wait_for_function(drawn)
    page.wait_for_selector("[data-testid=rule-props]")


def doc(page: Any) -> dict[str, Any]:
    """The edited document of Map & rules: rules, selection, undo depth."""
    return page.evaluate(  # type: ignore[no-any-return]
        "(() => { const d = window.prefleet.views.rules.doc;"
        " return {features: d.features, selected: d.selected, vertex: d.vertex, edits: d.edits, pois: d.pois}; })()"
    )


def corners(feature: dict[str, Any]) -> list[list[float]]:
    return feature["geometry"]["coordinates"][0][:-1]  # type: ignore[no-any-return]


def accessible(page: Any, view: str) -> None:
    """axe-core on the page as it is: no serious or critical violation (WCAG 2 A/AA rules)."""
    if not page.evaluate("typeof window.axe !== 'undefined'"):
        page.add_script_tag(content=AXE.read_text(encoding="utf-8"))
    result = page.evaluate(
        "axe.run(document, {runOnly: {type: 'tag', values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa']}})"
    )
    bad = [
        {"id": v["id"], "impact": v["impact"], "nodes": [n["target"] for n in v["nodes"]][:5]}
        for v in result["violations"]
        if v["impact"] in ("serious", "critical")
    ]
    assert bad == [], f"{view}: {json.dumps(bad)}"


def shot(page: Any, name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / name
    page.screenshot(path=str(path))
    return path


def overflowing(page: Any) -> list[str]:
    """Elements of the panel that run past its right edge (cut off, or the page scrolls sideways)."""
    return page.evaluate(  # type: ignore[no-any-return]
        """(() => {
          const aside = document.querySelector('aside');
          const edge = Math.min(aside.getBoundingClientRect().right, document.documentElement.clientWidth);
          const scrolls = (e) => e.closest('.scroll-x') !== null;  // a wide table scrolls in its own box
          return [...aside.querySelectorAll('*')]
            .filter((e) => !scrolls(e))
            .filter((e) => { const r = e.getBoundingClientRect(); return r.width > 0 && r.right > edge + 1; })
            .map((e) => `${e.tagName.toLowerCase()}${e.id ? '#' + e.id : ''}`);
        })()"""
    )


def count_sends(page: Any, method: str, path_end: str) -> str:
    """Count, in the page, the requests it sends (``method``, a path ending with ``path_end``):
    fetch is called in the same turn as the press that sends, so the count read right after a
    key press or a click says whether that press sent (no network event to wait for). Returns the
    expression that reads the count."""
    name = f"sent_{method}_{path_end}".replace("/", "_").replace("-", "_")
    page.evaluate(
        f"""(() => {{
          window.{name} = 0;
          const inner = window.fetch;
          window.fetch = (url, opts) => {{
            const u = new URL(String(url), location.href);
            const method = opts?.method || 'GET';
            if (method === {json.dumps(method)} && u.pathname.endsWith({json.dumps(path_end)})) window.{name}++;
            return inner(url, opts);
          }};
        }})()"""
    )
    return f"window.{name}"


def held(page: Any, pattern: str, method: str = "POST") -> list[Any]:
    """Hold the page's requests matching ``pattern`` (and ``method``) until ``release(routes)``:
    a fleet that is slow to answer, as the page sees it."""
    routes: list[Any] = []

    def hold(route: Any) -> None:
        if route.request.method == method:
            routes.append(route)
        else:
            route.continue_()

    page.route(pattern, hold)
    return routes


def release(page: Any, pattern: str, routes: list[Any]) -> None:
    """Let the held requests go on, and those after them."""
    for route in routes:
        route.continue_()
    routes.clear()
    page.unroute(pattern)
