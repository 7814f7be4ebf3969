"""The deterministic learner: thesis Examples 2-3 exactly, completeness, inconsistent answers."""

from __future__ import annotations

import itertools
from collections.abc import Iterable

import networkx as nx
import numpy as np
import pytest

from shared.lattice.graph import MotionGraph
from shared.learning import session as ls
from shared.learning.deterministic import Deterministic, TaskSearch, consistent_rows
from shared.learning.operators import DeterministicOperator, uniform_weights, user_type_weights
from shared.learning.session import Candidate
from shared.planning import InProcessPlanner, Pose, Task
from shared.planning.protocol import Planner
from shared.rules.features import explicit_feature_matrix
from tests.thesis_example import TASK, V2, V3, V4, V5, V8, G, S, example_planner

EPS = 1e-3


def run(
    planner: Planner,
    tasks: list[Task],
    w_user: np.ndarray,
    *,
    lower: np.ndarray,
    upper: np.ndarray,
    strategy: Deterministic,
    budget: int = 200,
) -> tuple[ls.SessionState, list[ls.Query]]:
    cfg = ls.SessionConfig("s", "spec", 1, "h", tuple(tasks), {}, strategy.name, budget, 0, lower, upper, EPS)
    w0 = upper.copy()  # penalties at their upper bound: P0 obeys every rule
    [p0] = planner.plan_batch(tasks, w0[None, :])
    state = ls.start(cfg, tuple(ls.Candidate(w0, r) for r in p0))
    operator = DeterministicOperator(w_user)
    shown = []
    while not state.done:
        q = strategy.propose(state, planner)
        if q is None:
            break
        shown.append(q)
        state = ls.answer(ls.pose_query(state, q), q.iteration, operator.answer(q))
    return state, shown


def test_examples_2_and_3_reproduce_exactly() -> None:
    planner = example_planner()
    task = Task("s->g", Pose(S, 0), Pose(G, 0))
    w_max = planner.plan(task, [np.inf, np.inf]).travel_time
    assert w_max == 8  # Lemma 2
    w_user = np.array([1.0, 2.5])  # costs: P0 8, P1 7.5, P2 7 -> the user's optimum is P2
    state, shown = run(
        planner, [task], w_user, lower=np.zeros(2), upper=np.full(2, w_max), strategy=Deterministic("minSearch")
    )
    assert [q.b.result.states.tolist() for q in shown] == [[S, V2, V5, V8, G], [S, V2, V3, V4, V5, V8, G]]
    assert [q.a.result.travel_time for q in shown] == [8, 4]  # the current best is always one of the two
    np.testing.assert_allclose(state.feasible.a, [[1.0, 1.0], [0.0, -1.0]])  # w1 + w2 <= 4 and w2 >= 2
    np.testing.assert_allclose(state.feasible.b, [4 - EPS, -2 - EPS])
    assert state.answers == 2 and state.best[0].result.phi.tolist() == [1, 0]  # ends with P2, nothing new left
    final = Deterministic("minSearch").final_weights(state)
    assert final[0] + final[1] == pytest.approx(4 - EPS, abs=1e-6) and final[1] >= 2
    assert planner.plan(task, final).phi.tolist() == [1, 0]


def random_problem(seed: int) -> tuple[InProcessPlanner, Task, np.ndarray, np.ndarray, np.ndarray, nx.DiGraph]:
    """A 3 x 4 grid, edges both ways with random times; 3 constraints on random edges."""
    rng = np.random.default_rng(seed)
    g = nx.grid_2d_graph(3, 4)
    nodes = {n: i for i, n in enumerate(g.nodes)}
    und = [(nodes[a], nodes[b]) for a, b in g.edges]
    edges = und + [(b, a) for a, b in und]
    times = np.tile(rng.uniform(1.0, 3.0, len(und)), 2)
    phi = np.zeros((len(edges), 3))
    for k in range(3):
        for e in rng.choice(len(und), 3, replace=False):
            phi[e, k] = phi[e + len(und), k] = 1.0
    graph, order = MotionGraph.from_edges(len(nodes), [a for a, _ in edges], [b for _, b in edges], times)
    planner = InProcessPlanner(graph, explicit_feature_matrix(phi[order], [1, 1, 1], graph.edge_duration))
    ref = nx.DiGraph()
    for (a, b), t, p in zip(edges, times, phi, strict=True):
        ref.add_edge(a, b, t=t, phi=p)
    task = Task("corner", Pose(0, 0), Pose(len(nodes) - 1, 0))
    upper = np.full(3, float(times.sum()))
    return planner, task, rng.uniform(0, 8, 3), np.zeros(3), upper, ref


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("policy", ["minSearch", "vertexSearch"])
def test_completeness_against_brute_force(seed: int, policy: str) -> None:
    planner, task, w_user, lower, upper, ref = random_problem(seed)
    best = min(
        sum(ref[a][b]["t"] + ref[a][b]["phi"] @ w_user for a, b in itertools.pairwise(p))
        for p in nx.all_simple_paths(ref, 0, ref.number_of_nodes() - 1)
    )
    state, _ = run(planner, [task], w_user, lower=lower, upper=upper, strategy=Deterministic(policy, i_max=1000))
    learned = state.best[0].result
    assert learned.travel_time + learned.phi @ w_user == pytest.approx(best, abs=1e-6)  # Proposition 2
    assert state.feasible.contains(w_user, tol=1e-6)


def test_multi_task_sessions_share_one_feasible_set() -> None:
    planner, task, w_user, lower, upper, _ = random_problem(3)
    n = planner.graph.n_states
    tasks = [task, Task("other", Pose(n - 1, 0), Pose(0, 0)), Task("mid", Pose(1, 0), Pose(n - 2, 0))]
    strategy = Deterministic("minSearch", subset=2)
    state, shown = run(planner, tasks, w_user, lower=lower, upper=upper, strategy=strategy)
    assert {q.task_index for q in shown} <= {0, 1, 2} and len({q.task_index for q in shown}) >= 2
    assert state.ended_because is None and strategy.propose(state, planner) is None  # converged: nothing new anywhere
    for i, t in enumerate(tasks):  # so every task, asked about or learned passively, drives its optimum
        got = state.best[i].result
        assert got.travel_time + got.phi @ w_user == pytest.approx(planner.plan(t, w_user).cost, abs=1e-6)


def test_inconsistent_answers_are_detected_and_the_oldest_dropped() -> None:
    planner = example_planner()
    task = Task("s->g", Pose(S, 0), Pose(G, 0))
    lower, upper = np.zeros(2), np.full(2, 8.0)
    cfg = ls.SessionConfig("s", "spec", 1, "h", (task,), {}, "deterministic:minSearch", 10, 0, lower, upper, EPS)
    p0 = planner.plan(task, upper)
    state = ls.start(cfg, (ls.Candidate(upper, p0),))
    strategy = Deterministic("minSearch")
    q1 = strategy.propose(state, planner)
    assert q1 is not None and q1.b.result.travel_time == 4
    state = ls.answer(ls.pose_query(state, q1), 1, "b")  # P1 over P0: w1 + w2 <= 4 - eps
    q2 = ls.Query(2, 0, state.best[0], ls.Candidate(upper, p0))
    state = ls.answer(ls.pose_query(state, q2), 2, "b")  # then P0 over P1: w1 + w2 >= 4 + eps. A contradiction.
    lp = strategy.lp(state)
    assert lp.is_empty(state.feasible.a, state.feasible.b)
    eff = consistent_rows(lp, state)
    assert eff.dropped == (1,)  # the oldest conflicting answer goes; the newest stands
    np.testing.assert_allclose(eff.a, [[-1.0, -1.0]])
    np.testing.assert_allclose(eff.b, [-4 - EPS])
    assert strategy.summary(state)["conflicts"] == [1]
    q3 = strategy.propose(state, planner)  # the session goes on in the recovered feasible set
    assert q3 is not None and q3.b.weights.sum() >= 4 + EPS - 1e-6


def test_user_generators() -> None:
    rng = np.random.default_rng(0)
    assert user_type_weights("low-trust", 10.0, rng).shape == (20,)
    assert user_type_weights("high-trust", 10.0, rng).min() >= 3.0
    assert user_type_weights("low-trust", 10.0, rng).max() <= 0.5
    w = uniform_weights(5, 0.05, 100.0, rng)
    assert w.shape == (5,) and w.max() <= 5.0


def test_an_answer_contradicting_the_answers_so_far_is_named() -> None:
    """On Fig. 4.3: keeping the detour over P1 says w1 + w2 >= 4 s; preferring P1 over it again says
    the opposite, so the second answer contradicts query 1 (and agreeing with it does not)."""
    planner = example_planner()
    upper = np.full(2, 8.0)
    cfg = ls.SessionConfig("s", "spec", 1, "h", (TASK,), {}, "deterministic:minSearch", 10, 0, np.zeros(2), upper, EPS)
    p0, p1 = planner.plan(TASK, upper), planner.plan(TASK, [0.0, 0.0])
    pair = (ls.Candidate(upper, p0), ls.Candidate(np.zeros(2), p1))
    state = ls.answer(ls.pose_query(ls.start(cfg, (pair[0],)), ls.Query(1, 0, *pair)), 1, "a")
    again = ls.Query(2, 0, *pair)
    strategy = Deterministic("minSearch")
    assert strategy.contradiction(state, again, "a") is None
    assert strategy.contradiction(state, again, "b") == "it contradicts the answer to iteration 1"


def test_an_answer_no_weights_explain_on_its_own_says_so() -> None:
    """With weights up to 1 s each (w1 + w2 <= 2), keeping the detour over P1 (w1 + w2 >= 4 s) is
    explained by no weights, and by no earlier answer: there is none to name."""
    planner = example_planner()
    upper = np.full(2, 1.0)
    cfg = ls.SessionConfig("s", "spec", 1, "h", (TASK,), {}, "deterministic:minSearch", 10, 0, np.zeros(2), upper, EPS)
    p0, p1 = planner.plan(TASK, np.full(2, 8.0)), planner.plan(TASK, [0.0, 0.0])
    pair = (ls.Candidate(upper, p0), ls.Candidate(np.zeros(2), p1))
    state = ls.start(cfg, (pair[0],))
    strategy = Deterministic("minSearch")
    first = ls.Query(1, 0, *pair)
    assert strategy.contradiction(state, first, "b") is None
    assert strategy.contradiction(state, first, "a") == "no weights of the rules within their bounds explain it"


class CountingPlanner:
    """Counts the shortest paths asked of an in-process planner."""

    def __init__(self, inner: InProcessPlanner) -> None:
        self.inner, self.plans = inner, 0

    @property
    def dim(self) -> int:
        return self.inner.dim

    def plan_batch(self, tasks: list[Task], weights: np.ndarray) -> list[list[ls.PlanResult]]:
        self.plans += len(tasks) * np.atleast_2d(weights).shape[0]
        return self.inner.plan_batch(tasks, weights)


def cheap_session(seed: int, policy: str) -> tuple[list[ls.Query], int]:
    """A three-task session on :func:`random_problem`: the queries shown and the paths planned."""
    planner, task, w_user, lower, upper, _ = random_problem(seed)
    n = planner.graph.n_states
    tasks = [task, Task("back", Pose(n - 1, 0), Pose(0, 0)), Task("mid", Pose(1, 0), Pose(n - 2, 0))]
    counting = CountingPlanner(planner)
    _, shown = run(counting, tasks, w_user, lower=lower, upper=upper, strategy=Deterministic(policy, subset=2))
    return shown, counting.plans


def eager_first_new(self: TaskSearch, weights: Iterable[np.ndarray]) -> Candidate | None:
    every = list(weights)  # every candidate weight computed and planned at once
    return TaskSearch._first_new(self, every) if every else None


def test_the_cheap_steps_plan_no_weight_after_the_first_new_path_and_ask_the_same(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    lazy_plans = eager_plans = 0
    for seed, policy in itertools.product(range(6), ["ruleSearch", "minSearch"]):
        lazy, plans = cheap_session(seed, policy)
        lazy_plans += plans
        with monkeypatch.context() as m:  # every candidate weight of a step planned at once, as before
            m.setattr(TaskSearch, "_first_new_lazily", eager_first_new)
            eager, plans = cheap_session(seed, policy)
        eager_plans += plans
        assert [(q.iteration, q.task_index) for q in lazy] == [(q.iteration, q.task_index) for q in eager]
        for a, b in zip(lazy, eager, strict=True):
            np.testing.assert_array_equal(a.b.weights, b.b.weights)
            np.testing.assert_array_equal(a.b.result.edges, b.b.result.edges)
    assert lazy_plans < eager_plans
