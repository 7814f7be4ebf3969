"""The probabilistic strategies in a session on thesis Fig. 4.3 (tests/thesis_example.py).

A deterministic operator with ``w_user = [3, 2]`` prefers the detour (8 s, no rule broken) over
P1 (4 s + 3 + 2) and P2 (6 s + 3). Every strategy's queries keep the current path, its answers
fold into the session, and a replayed session proposes the same next query.
"""

import dataclasses

import numpy as np
import pytest

from shared.contracts.base import Contract
from shared.contracts.log import AnswerEvent
from shared.learning import session as ls
from shared.learning.probabilistic.fleet import FLEET_STRATEGIES, FleetProbabilistic
from shared.learning.strategies import make_strategy
from tests.shared.learning.test_session import stored
from tests.thesis_example import TASK, example_planner


def start(name: str, budget: int = 6) -> tuple[ls.SessionState, list[tuple[str, Contract]]]:
    planner = example_planner()
    upper = np.full(2, 8.0)
    cfg = ls.SessionConfig(
        "s", "spec", 1, "h" * 64, (TASK,), {}, name, budget, 3, np.zeros(2), upper, 1e-3, subset=1, p_hat=0.9
    )
    p0 = planner.plan(TASK, np.full(2, 0.5))  # P1 (4 s, both rules broken) as the first path
    initial = (ls.Candidate(np.full(2, 0.5), p0),)
    return ls.start(cfg, initial), [("created", ls.created_event(cfg, initial))]


def cost(r: object, w: np.ndarray) -> float:
    return float(r.travel_time + r.phi @ w)  # type: ignore[attr-defined]


@pytest.mark.parametrize("name", FLEET_STRATEGIES)
def test_a_session_reaches_the_users_path_and_replays(name: str) -> None:
    planner = example_planner()
    w_user = np.array([3.0, 2.0])
    state, log = start(name)
    strat = make_strategy(state.config)
    assert isinstance(strat, FleetProbabilistic)
    while not state.done:
        q = strat.propose(state, planner)
        if q is None:
            break
        assert q.a is state.best[q.task_index]  # the current path is kept
        assert not q.b.result.equivalent_to(q.a.result)
        log.append(("query", ls.query_event(q)))
        state = ls.pose_query(state, q)
        choice = "a" if cost(q.a.result, w_user) <= cost(q.b.result, w_user) else "b"
        log.append(("answer", AnswerEvent(iteration=q.iteration, choice=choice)))
        state = ls.answer(state, q.iteration, choice)
    assert state.best[0].result.travel_time == 8.0  # the detour, optimal for the user
    w = strat.final_weights(state)
    assert w.shape == (2,) and np.all(w >= 0) and np.all(w <= 8.0)
    assert planner.plan(TASK, w).travel_time == 8.0  # the estimate's own path is the user's too
    summary = strat.summary(state)
    posterior = summary["posterior"]
    assert len(posterior["mean"]) == len(posterior["std"]) == 2  # type: ignore[index]
    if name == "merr":
        assert summary["regions"][0]["travel_time"] == 8.0  # type: ignore[index]
    replayed = ls.replay(stored(log))
    if not state.done:
        fresh = make_strategy(replayed.config)
        a, b = strat.propose(state, planner), fresh.propose(replayed, planner)
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            assert a.b.result.equivalent_to(b.b.result)


def test_an_unknown_strategy_names_the_choices() -> None:
    state, _ = start("merr")
    with pytest.raises(Exception, match="merr"):
        make_strategy(dataclasses.replace(state.config, strategy="bayes"))


def test_asking_again_adds_no_weight_twice() -> None:
    planner = example_planner()
    state, _ = start("regret")
    strat = FleetProbabilistic("regret", samples=20)
    first = strat.propose(state, planner)
    pool = strat.pools[0].pool
    assert first is not None and pool is not None
    held = pool.weights.shape[0]
    assert held == 24  # the first path's weight, the fastest path's, one per rule it breaks (c1, c2), 20 drawn
    again = strat.propose(state, planner)
    assert again is not None and again.b.result.equivalent_to(first.b.result)
    assert strat.pools[0].pool is not None and strat.pools[0].pool.weights.shape[0] == held
    assert strat.plans == 23


def test_every_rule_the_fastest_path_breaks_appears_in_a_candidate_and_draws_span_decades() -> None:
    planner = example_planner()
    state, _ = start("merr")
    strat = FleetProbabilistic("merr", samples=200)
    strat.propose(state, planner)
    pool = strat.pools[0].pool
    assert pool is not None
    assert all((pool.features[:, i] > 0).any() for i in range(2))  # c1 and c2 each broken by some candidate
    penalties = pool.weights[:, :2][(pool.weights[:, :2] > 0).all(axis=1)]
    spread = np.log10(penalties.max(axis=0) / penalties.min(axis=0))
    assert (spread > 2.0).all()  # log-uniform: the draws cover more than two decades below the cap


def test_a_pair_answered_once_is_not_asked_again() -> None:
    planner = example_planner()
    state, _ = start("merr", budget=12)
    strat = FleetProbabilistic("merr")
    asked = []
    while not state.done:
        q = strat.propose(state, planner)
        if q is None:
            break
        pair = frozenset([(q.a.result.travel_time, *q.a.result.phi), (q.b.result.travel_time, *q.b.result.phi)])
        assert pair not in asked
        asked.append(pair)
        state = ls.answer(ls.pose_query(state, q), q.iteration, "a")  # always keep the current path
