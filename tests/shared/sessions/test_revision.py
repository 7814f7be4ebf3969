"""The revised specification in words and units, on thesis Fig. 4.3 (tests/thesis_example.py).

A penalty made soft says when robots now break it, in the words the README and the terminal use;
one kept hard shows no number: its weight is a bound (the thesis' summed traversal time), and
the interval shown beside it stops at the session's cap, so a number would lie outside it.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.contracts.common import TaskMsg
from shared.contracts.learner import SessionCreate
from shared.sessions.memory import World
from shared.sessions.revision import outcomes
from tests.thesis_example import TASK, example_session_planner


@pytest.fixture
def world() -> World:
    w = World()
    w.specs.add("fig")
    w.planners["fig"] = example_session_planner()
    return w


def start(world: World) -> None:
    req = SessionCreate(
        session_id="s1",
        spec_id="fig",
        tasks=[TaskMsg.of(TASK)],
        strategy="deterministic",
        policy="minSearch",  # asks first about P1, which breaks both rules to save 4 s
        budget=4,
        publish="at once",
    )
    world.service().create(req)


def test_a_rule_made_soft_says_when_robots_now_break_it(world: World) -> None:
    start(world)
    svc = world.service()
    svc.replay()
    svc.answer("s1", 1, "b")  # P1 over P0: breaking c1 and c2 is worth less than the 4 s it saves
    rev = svc.revision("s1")
    [c1, c2] = rev.constraints
    assert (c1.status, c2.status) == ("made soft", "made soft")
    assert c1.weight is not None and c2.weight is not None
    assert min(c1.weight, c2.weight) > 0.1 and c1.weight + c2.weight < 4.0 + 1e-6  # shared, not one at 0
    for soft in (c1, c2):
        assert soft.words == (
            f"made soft: robots now break it (entering it) when that saves more than {soft.weight:.1f} s"
            " per lattice edge that breaks it"
        )
    assert not any(c.words.startswith("learned") for c in rev.constraints)  # the status and its words agree


def test_a_weight_of_zero_says_robots_break_it_whenever_that_saves_time(world: World) -> None:
    start(world)
    svc = world.service()
    svc.replay()
    svc.answer("s1", 1, "b")
    rt = svc._runtime("s1")
    table = world.planners["fig"].constraints().constraints
    [c1, _], _ = outcomes(rt.state, table, np.array([0.0, 2.0]))
    assert c1.status == "made soft" and c1.weight == 0.0
    assert c1.words == (
        "made soft: robots now break it (entering it) whenever that saves any time"
        " (0.0 s per lattice edge that breaks it)"
    )


def test_a_rule_asked_and_kept_hard_shows_no_bound_as_a_number(world: World) -> None:
    start(world)
    svc = world.service()
    svc.replay()
    svc.answer("s1", 1, "a")  # P0 over P1: the rules stay worth more than any detour
    rev = svc.revision("s1")
    upper = [c.upper for c in world.planners["fig"].constraints().constraints]
    assert rev.weights == pytest.approx(upper)  # what is written stays the bound ...
    for c in rev.constraints:
        assert (c.status, c.asked) == ("kept hard", True)
        assert c.weight is None  # ... but it is not shown as a learned number
        assert c.interval is not None and c.interval[1] < upper[c.index]  # the interval stops at the cap
        assert c.words == "asked and kept hard: entering it is worth more than any detour of these tasks"
