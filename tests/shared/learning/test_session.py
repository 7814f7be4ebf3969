"""The session fold: replaying the log rebuilds the state exactly; out-of-order events are refused."""

import numpy as np
import pytest

from shared.contracts.base import Contract, encode
from shared.contracts.log import AnswerEvent, FinishedEvent
from shared.errors import Conflict, InvalidInput
from shared.learning import session as ls
from tests.thesis_example import TASK, example_planner


def stored(log: list[tuple[str, Contract]]) -> list[Contract]:
    """The events as spec_store returns them: through msgpack, by kind."""
    return [ls.parse_event(kind, encode(event)) for kind, event in log]


def started() -> tuple[ls.SessionState, list[tuple[str, Contract]]]:
    planner = example_planner()
    upper = np.full(2, 8.0)
    cfg = ls.SessionConfig(
        "s1",
        "spec",
        2,
        "h" * 64,
        (TASK,),
        {TASK.task_id: ("r1",)},
        "deterministic:minSearch",
        5,
        7,
        np.zeros(2),
        upper,
        1e-3,
        subset=3,
    )
    initial = (ls.Candidate(upper, planner.plan(TASK, upper)),)
    p1 = planner.plan(TASK, [0.0, 0.0])
    query = ls.Query(1, 0, initial[0], ls.Candidate(np.zeros(2), p1))
    log = [
        ("created", ls.created_event(cfg, initial)),
        ("query", ls.query_event(query)),
        ("answer", AnswerEvent(iteration=1, choice="b")),
    ]
    state = ls.answer(ls.pose_query(ls.start(cfg, initial), query), 1, "b")
    return state, log


def test_replaying_the_log_rebuilds_the_state() -> None:
    live, log = started()
    replayed = ls.replay(stored(log))
    assert replayed.config.subset == 3 and replayed.config.robots == {TASK.task_id: ("r1",)}
    assert replayed.answers == live.answers == 1
    np.testing.assert_array_equal(replayed.feasible.a, live.feasible.a)
    np.testing.assert_array_equal(replayed.feasible.b, live.feasible.b)
    assert replayed.best[0].result.travel_time == live.best[0].result.travel_time == 4.0
    assert replayed.row_answer == (1,) and len(replayed.shown) == 1


@pytest.mark.parametrize("kind", ["finished", "closed"])  # "closed": its name in logs written before
def test_a_finished_event_ends_the_queries_with_its_reason(kind: str) -> None:
    _, log = started()
    state = ls.replay(stored([*log, (kind, FinishedEvent(reason="budget spent"))]))
    assert state.done and state.lifecycle == "done" and state.ended_because == "budget spent"
    assert state.pending is None


def test_out_of_order_events_are_conflicts() -> None:
    state, log = started()
    with pytest.raises(Conflict, match=r"^session s1: iteration 1 is not pending \(no query is pending yet\)$"):
        ls.answer(state, 1, "a")  # answered already
    posed = ls.pose_query(state, ls.Query(2, 0, state.best[0], state.best[0]))
    with pytest.raises(Conflict, match=r"^session s1: iteration 3 is not pending \(iteration 2 is pending\)$"):
        ls.answer(posed, 3, "a")
    with pytest.raises(Conflict, match=r"^session s1: iteration 2 is not pending \(the session is done\)$"):
        ls.answer(ls.finish(posed, "finished by the test"), 2, "a")
    q = ls.Query(3, 0, state.best[0], state.best[0])
    with pytest.raises(Conflict):
        ls.pose_query(state, q)  # query 2 comes next, not 3
    with pytest.raises(InvalidInput):
        ls.replay(stored([("answer", AnswerEvent(iteration=1, choice="a"))]))  # a log must start with 'created'
    [created] = stored(log[:1])
    with pytest.raises(Conflict):
        ls.replay([created, created])  # created twice
    with pytest.raises(InvalidInput, match="kind"):
        ls.parse_event("bogus", encode(AnswerEvent(iteration=1, choice="a")))
    with pytest.raises(InvalidInput, match="iteration: expected a value"):
        ls.parse_event("answer", encode(log[0][1]))  # a created event's body is no answer
    with pytest.raises(InvalidInput):
        ls.answer(ls.pose_query(state, ls.Query(2, 0, state.best[0], state.best[0])), 2, "maybe")
