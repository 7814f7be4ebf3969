"""The revised specification in words and units, on thesis Fig. 4.3 (tests/thesis_example.py).

A penalty made soft says when robots now break it, in the words the README and the terminal use;
one kept hard shows no number: its weight is a bound (the thesis' summed traversal time), and
the interval shown beside it stops at the session's cap, so a number would lie outside it.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.contracts.common import ConstraintInfo, TaskMsg
from shared.contracts.learner import SessionCreate
from shared.learning.state import SessionState
from shared.sessions.memory import World
from shared.sessions.revision import outcomes
from tests.thesis_example import TASK, example_session_planner


@pytest.fixture
def world() -> World:
    w = World()
    w.specs.add("fig")
    w.planners["fig"] = example_session_planner()
    return w


def start(world: World, spec_id: str = "fig") -> None:
    req = SessionCreate(
        session_id="s1",
        spec_id=spec_id,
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


@pytest.fixture
def lane_world() -> World:
    """Fig. 4.3 with c2 (edge 2-5) a lane's reward: P1 follows it, P0 and P2 do not."""
    w = World()
    w.specs.add("lane")
    w.planners["lane"] = example_session_planner(signs=(1, -1))
    return w


@pytest.mark.parametrize("answer", ["a", "b"])
def test_a_lane_reward_no_answer_bounded_reads_as_kept(lane_world: World, answer: str) -> None:
    """P0 against P1 bounds only w1 + w2 (at least or at most 4 s): any lane worth within its
    bounds fits, so the lane was asked about but not learned; the penalty's status is as before."""
    start(lane_world, "lane")
    svc = lane_world.service()
    svc.replay()
    assert svc.status("s1").pending is not None
    svc.answer("s1", 1, answer)
    rev = svc.revision("s1")
    [c1, lane] = rev.constraints
    bounds = [(c.lower, c.upper) for c in lane_world.planners["lane"].constraints().constraints]
    assert lane.asked and lane.interval == pytest.approx(list(bounds[1]))  # its whole bounds
    assert lane.status == "kept" and lane.words.startswith("asked, but no answer bounded it: following the lane")
    assert rev.rules[1].status == "kept"
    assert c1.status == ("kept hard" if answer == "a" else "made soft")


def answered_once(world: World) -> tuple[SessionState, list[ConstraintInfo]]:
    """The lane world's session after one "a" answer: its state and constraint table."""
    start(world, "lane")
    svc = world.service()
    svc.replay()
    svc.answer("s1", 1, "a")
    return svc._runtime("s1").state, list(world.planners["lane"].constraints().constraints)


def test_a_lane_reward_the_answers_moved_reads_as_learned(lane_world: World) -> None:
    state, table = answered_once(lane_world)
    lower, upper = table[1].lower, table[1].upper
    weights = np.array([5.0, lower])
    full = [[4.0, 17.0], [lower, upper]]
    [_, kept], _ = outcomes(state, table, weights, intervals=full)
    [_, moved], [_, rule] = outcomes(state, table, weights, intervals=[[4.0, 17.0], [lower, upper / 2 + lower / 2]])
    assert kept.status == "kept"
    assert moved.status == rule.status == "learned" and moved.words.startswith("learned: following the lane")


def test_a_lane_no_answer_bounded_alone_but_the_revision_moved_says_so(lane_world: World) -> None:
    """A lane asked about with its whole bounds as interval, whose revised worth differs from the one
    the session started from: its words give both numbers instead of claiming it is kept."""
    state, table = answered_once(lane_world)
    lower, upper = table[1].lower, table[1].upper
    was = float(state.initial[0].weights[1])
    moved = (lower + upper) / 2 if abs((lower + upper) / 2 - was) > 0.1 else lower
    full = [[4.0, 17.0], [lower, upper]]
    [_, same], _ = outcomes(state, table, np.array([5.0, was]), intervals=full)
    [_, lane], [_, rule] = outcomes(state, table, np.array([5.0, moved]), intervals=full)
    assert same.status == "kept"
    assert lane.status == rule.status == "learned"
    assert f"worth {-moved:.2f} s per" in lane.words and f"(was {-was:.2f})" in lane.words
    assert lane.words.endswith("no answer bounded it alone")
