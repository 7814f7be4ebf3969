"""Closing a session in a real browser: offered to the roles that may close it, confirmed in a
dialog with a reason, then the page and every other page on the session show who closed it and
why, it takes no answers and cannot be accepted, and its robot is told to stop; the Robots view
shows who holds a robot, and where each robot is as it reports driving its path. One fleet for the
module."""

from __future__ import annotations

import itertools
import math
import re
import time
from typing import Any

import pytest

from tests.integration.terminal_support import Pages, Terminal, accessible, auth, needs_browser

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = needs_browser
TASK = {"from": "dock-1", "to": "rack-3b"}


def start(terminal: Terminal, spec_id: str, **body: Any) -> dict[str, Any]:
    terminal.new_spec(spec_id)
    r = terminal.http.post(
        "/sessions",
        json={"spec_id": spec_id, "strategy": "deterministic", "budget": 3, "tasks": [TASK], **body},
        headers=auth("fleet-manager"),
    )
    assert r.status_code == 201, r.text
    return r.json()  # type: ignore[no-any-return]


def test_a_fleet_manager_closes_a_session_and_every_page_says_so(terminal: Terminal, page_for: Pages) -> None:
    sid = start(terminal, "closing", robots={"dock-1->rack-3b": ["robot-1"]})["session_id"]
    operator = page_for("operator", f"/ui/sessions/{sid}")
    operator.wait_for_selector("#path-a")
    assert operator.locator("#close-session").count() == 0  # it names a robot: closing moves it (fleet.assign)
    manager = page_for("fleet-manager", f"/ui/sessions/{sid}")
    manager.wait_for_selector("#path-a")
    manager.click("#close-session")
    manager.wait_for_selector("#close-confirm[open]")
    assert "robot-1" in manager.text_content("#close-confirm")
    accessible(manager, "the close dialog")
    manager.fill("#close-reason", "the dock is being rebuilt")
    manager.click("#close-confirm-ok")
    manager.wait_for_selector("#closure")
    said = manager.text_content("#closure")
    assert said.startswith("Closed without accepting, by dev-fleet-manager via gateway on ") and (
        "the dock is being rebuilt" in said
    ), said
    assert manager.is_disabled("#accept") and manager.locator("#close-session").count() == 0
    accessible(manager, "a closed session")
    operator.wait_for_selector("#closure")  # by server push
    assert operator.locator("#path-a").count() == 0 and operator.locator(".answer").count() == 0
    status = terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")).json()
    assert status["state"] == "closed" and status["closure"]["reason"] == "the dock is being rebuilt"
    robots = terminal.http.get("/fleet/robots", headers=auth("viewer")).json()["robots"]
    robot = next(r for r in robots if r["robot_id"] == "robot-1")
    assert robot["poses"] == [] and robot["reason"].startswith(f"session {sid} was closed by dev-fleet-manager")
    manager.reload()  # the state is the session's own: it survives a reload
    manager.wait_for_selector("#closure")
    manager.click("text=← all sessions")
    manager.wait_for_selector(f"#session-list li[data-session='{sid}']")
    assert manager.text_content(f"#session-list li[data-session='{sid}']").endswith(", closed")


def test_an_operator_closes_a_session_without_robots(terminal: Terminal, page_for: Pages) -> None:
    sid = start(terminal, "plain", session_id="plain")["session_id"]
    operator = page_for("operator", f"/ui/sessions/{sid}")
    operator.wait_for_selector("#path-a")
    operator.click("#close-session")
    operator.wait_for_selector("#close-confirm[open]")
    operator.click("#close-confirm-cancel")  # cancelled: nothing happens
    assert terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")).json()["state"] == "open"
    operator.click("#close-session")
    operator.click("#close-confirm-ok")
    operator.wait_for_selector("#closure")
    assert terminal.http.get(f"/sessions/{sid}", headers=auth("viewer")).json()["closure"]["reason"] == ""
    viewer = page_for("viewer", f"/ui/sessions/{sid}")
    viewer.wait_for_selector("#closure")
    assert viewer.locator("#close-session").count() == 0


def test_the_robots_view_names_the_session_holding_a_robot_until_it_is_closed(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("holding")
    doc = {"assignments": [{"robot_id": "robot-2", "spec_id": "holding", "task": TASK}]}
    put = terminal.http.put("/fleet/assignments", json=doc, headers=auth("fleet-manager"))
    assert put.status_code == 200 and put.json()["robots_held"] == {}, put.text
    viewer = page_for("viewer", "/ui/robots")
    viewer.wait_for_selector("tr[data-robot=robot-2] .held-by")
    assert viewer.text_content("tr[data-robot=robot-2] .held-by") == ""
    body = {"spec_id": "holding", "strategy": "deterministic", "budget": 3, "tasks": [TASK]}
    created = terminal.http.post(
        "/sessions", json={**body, "robots": {"dock-1->rack-3b": ["robot-2"]}}, headers=auth("fleet-manager")
    )
    assert created.status_code == 201, created.text
    sid = created.json()["session_id"]
    # its start path is pushed with the session that holds the robot now
    viewer.wait_for_function(
        f"document.querySelector('tr[data-robot=robot-2] .held-by')?.textContent === 'session {sid}'"
    )
    again = terminal.http.put("/fleet/assignments", json=doc, headers=auth("fleet-manager"))
    assert again.json()["robots_held"] == {"robot-2": sid}, again.text
    accessible(viewer, "Robots with a held robot")
    closed = terminal.http.post(f"/sessions/{sid}/close", json={}, headers=auth("fleet-manager"))
    assert closed.status_code == 200, closed.text
    viewer.wait_for_function("document.querySelector('tr[data-robot=robot-2] .held-by')?.textContent === ''")
    assert "back to its fleet task" in viewer.text_content("tr[data-robot=robot-2]")


def robot(terminal: Terminal, robot_id: str) -> dict[str, Any]:
    robots = terminal.http.get("/fleet/robots", headers=auth("viewer")).json()["robots"]
    return next(r for r in robots if r["robot_id"] == robot_id)


def off_path(point: tuple[float, float], poses: list[list[float]]) -> float:
    """The distance in metres from ``point`` to the polyline through ``poses``."""
    (px, py), best = point, math.inf
    for (ax, ay), (bx, by) in itertools.pairwise(poses):
        dx, dy = bx - ax, by - ay
        f = 0.0 if dx == dy == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)))
        best = min(best, math.hypot(px - ax - f * dx, py - ay - f * dy))
    return best


def test_the_robots_view_shows_a_robot_moving_along_its_path_until_it_arrives(
    terminal: Terminal, page_for: Pages
) -> None:
    terminal.new_spec("driving")
    doc = {"assignments": [{"robot_id": "robot-3", "spec_id": "driving", "task": TASK}]}
    put = terminal.http.put("/fleet/assignments", json=doc, headers=auth("fleet-manager"))
    assert put.status_code == 200, put.text
    viewer = page_for("viewer", "/ui/robots")
    seen: list[dict[str, Any]] = []
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:  # the robot reports 4 times a second
        r = robot(terminal, "robot-3")
        s = r["status"]
        if s is not None and s["seq"] == r["seq"]:  # it drives the path it was sent
            assert r["status_age_s"] is not None and 0 <= r["status_age_s"] < 5
            if not seen or s["stamp"] != seen[-1]["stamp"]:
                seen.append({**s, "path": r["poses"]})
            if s["state"] == "arrived":
                break
        time.sleep(0.2)
    else:
        raise AssertionError(f"robot-3 did not arrive: {seen[-3:]}")
    driving = [s for s in seen if s["state"] == "driving"]
    assert len({(round(s["x"], 2), round(s["y"], 2)) for s in driving}) >= 2, driving  # it moved
    progress = [s["progress"] for s in seen]
    assert progress == sorted(progress) and progress[-1] == 1.0
    assert all(off_path((s["x"], s["y"]), s["path"]) < 0.5 for s in seen)  # along its path
    goal = seen[-1]["path"][-1]
    assert math.hypot(seen[-1]["x"] - goal[0], seen[-1]["y"] - goal[1]) < 1e-6 and seen[-1]["speed"] == 0.0
    viewer.wait_for_function("document.querySelector('tr[data-robot=robot-3] .state')?.textContent === 'arrived'")
    text = viewer.text_content("tr[data-robot=robot-3] .position") or ""
    shown = re.fullmatch(r"(-?[\d.]+), (-?[\d.]+) m, (-?\d+)°", text)
    assert shown is not None, viewer.text_content("tr[data-robot=robot-3]")
    assert abs(float(shown[1]) - goal[0]) <= 0.051 and abs(float(shown[2]) - goal[1]) <= 0.051
    assert re.fullmatch(r"\d+ s ago", viewer.text_content("tr[data-robot=robot-3] .heard") or ""), viewer.content()
