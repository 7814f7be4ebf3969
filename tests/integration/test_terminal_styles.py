"""Driving styles in the operator terminal (Chromium via Playwright): the table and the comparison."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.integration.conftest import open_fleet, store_site
from tests.integration.terminal_support import Pages, Terminal, accessible, auth, needs_browser, shot
from tests.style_example import small_style

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser


@pytest.fixture(scope="module")
def terminal(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Terminal]:
    tmp = tmp_path_factory.mktemp("styles")
    with open_fleet(tmp) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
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
