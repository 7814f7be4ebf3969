"""make_strategy builds the strategy of every registry name, and the random strategy's queries.

On thesis Fig. 4.3 (tests/thesis_example.py): P0 is the 8 s detour, P1 breaks both rules in 4 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning import defaults, registry
from shared.learning import session as ls
from shared.learning.deterministic import Deterministic
from shared.learning.probabilistic.fleet import FLEET_STRATEGIES, FleetProbabilistic
from shared.learning.strategies import RandomFeasible, make_strategy
from tests.thesis_example import TASK, example_planner


def config(strategy: str, seed: int = 3) -> ls.SessionConfig:
    return ls.SessionConfig(
        "s", "spec", 1, "h" * 64, (TASK,), {}, strategy, 6, seed, np.zeros(2), np.full(2, 8.0), 1e-3, subset=1
    )


def started(strategy: str, seed: int = 3) -> ls.SessionState:
    w0 = np.full(2, 8.0)  # every rule obeyed: the detour
    return ls.start(config(strategy, seed), (ls.Candidate(w0, example_planner().plan(TASK, w0)),))


@pytest.mark.parametrize("name", [n for n in registry.NAMES if n not in ("deterministic", "corrections")])
def test_every_registry_strategy_is_built_under_its_name(name: str) -> None:
    strategy = make_strategy(config(name))
    assert strategy.name == name
    assert isinstance(strategy, FleetProbabilistic if name in FLEET_STRATEGIES else RandomFeasible)


def test_the_fleet_strategies_are_the_registrys_probabilistic_learners() -> None:
    assert set(FLEET_STRATEGIES) == set(registry.RULE_LEARNERS) - {"deterministic", "random"}
    built = make_strategy(config("merr"))
    assert isinstance(built, FleetProbabilistic)
    assert (built.samples, built.per_iteration, built.beta_hat) == (
        defaults.POOL_SAMPLES,
        defaults.PER_ITERATION,
        defaults.BETA_HAT,
    )


@pytest.mark.parametrize("policy", defaults.POLICIES)
def test_a_deterministic_session_gets_its_policy(policy: str) -> None:
    strategy = make_strategy(config(f"deterministic:{policy}"))
    assert isinstance(strategy, Deterministic)
    assert (strategy.policy, strategy.subset, strategy.i_max) == (policy, 1, defaults.I_MAX)


@pytest.mark.parametrize("name", ["deterministic", "nonsense"])
def test_a_name_without_a_strategy_is_refused(name: str) -> None:
    with pytest.raises(InvalidInput) as err:
        make_strategy(config(name))
    assert err.value.field == "strategy"


def test_a_corrections_session_needs_its_cost_map() -> None:
    with pytest.raises(InvalidInput) as err:
        make_strategy(config("corrections"))
    assert err.value.field == "cost_map"


def test_random_shows_a_new_path_of_a_feasible_weight() -> None:
    state = started("random")
    q = RandomFeasible().propose(state, example_planner())
    assert q is not None and q.iteration == 1 and q.task_index == 0
    assert q.a is state.best[0]
    assert not q.b.result.equivalent_to(q.a.result)  # the detour is not shown again
    assert q.b.result.travel_time < 8.0  # a shortcut: it breaks a rule
    assert np.all(q.b.weights >= 0) and np.all(q.b.weights <= 8.0)


def test_random_keeps_to_the_learned_half_spaces_and_is_seeded() -> None:
    state = started("random")
    planner = example_planner()
    q = RandomFeasible().propose(state, planner)
    assert q is not None
    state = ls.answer(ls.pose_query(state, q), 1, "a")  # the detour over the shortcut: rows on w
    learned, _ = state.active()
    again = RandomFeasible().propose(state, planner)
    assert again is not None and again.iteration == 2
    assert learned.contains(again.b.weights)
    assert not again.b.result.equivalent_to(state.best[0].result)
    assert not again.b.result.equivalent_to(q.b.result)  # the refused shortcut is outside F now
    twin = RandomFeasible().propose(state, planner)
    assert twin is not None and np.array_equal(twin.b.weights, again.b.weights)
