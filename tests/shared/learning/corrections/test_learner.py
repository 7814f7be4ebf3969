"""Algorithm 7: completeness (Proposition 5) against brute force on the 3 x 3 grid."""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import Conflict
from shared.learning.corrections.learner import CorrectionsLearner
from shared.planning.task import PlanResult
from tests.shared.learning.corrections.grid3 import all_paths, grid3, move_cost, task

TASKS = [task(0, 8), task(2, 6), task(0, 5), task(7, 1)]
EPS = 0.01


def brute_force_corrector(edges: list[tuple[int, int]], w: np.ndarray, u: np.ndarray, adversarial: bool):  # type: ignore[no-untyped-def]
    """Assumption 2 by enumeration: the optimum, or (adversarial) the costliest path still cheaper than P."""

    def correct(planner, t, shown: PlanResult):  # type: ignore[no-untyped-def]
        s, g = int(t.start.x), int(t.goal.x)
        paths = sorted(all_paths(s, g), key=lambda m: move_cost(m, w, u))
        c_p = move_cost([edges[e] for e in shown.edges], w, u)
        better = [m for m in paths if move_cost(m, w, u) < c_p - EPS]
        if not better:
            return None
        moves = better[-1] if adversarial else better[0]
        # the same path as a plan: the planner with huge weights off the path returns exactly it
        on = {(a, b) for a, b in moves}
        off = np.array([0.0 if edges[e] in on else 1e3 for e in range(len(edges))])
        res = planner.plan_states(
            t.task_id,
            sources=planner.resolve_start(t),
            targets=planner.resolve_goal(t),
            costs=planner.graph.edge_duration + off,
            w=np.zeros(planner.dim),
        )
        assert [edges[e] for e in res.edges] == moves
        return res

    return correct


@pytest.mark.parametrize(
    ("seed", "adversarial", "lam", "revisit"),
    # the adversarial seeds are ones whose slow user needs more corrections than there are tasks
    [(0, False, 0.5, True), (0, True, 0.5, True), (2, True, 0.0, True), (3, False, 0.9, True), (2, True, 0.0, False)],
)
def test_completeness_against_brute_force(seed: int, adversarial: bool, lam: float, revisit: bool) -> None:
    """Finitely many iterations, no corrected path shown twice (Proposition 5), and with revisiting
    every task's optimal path under the final weights is optimal by enumeration."""
    planner, f, edges = grid3()
    rng = np.random.default_rng(seed)
    w_star, u_star = rng.uniform(0, 4, f.n_cells), rng.uniform(1, 3, f.n_motions)
    correct = brute_force_corrector(edges, w_star, u_star, adversarial)
    learner = CorrectionsLearner(f, lam=lam, eps=EPS)
    state = learner.start(len(TASKS))
    n_paths = sum(len(all_paths(int(t.start.x), int(t.goal.x))) for t in TASKS)
    shown: dict[int, list[tuple[int, ...]]] = {}
    for _ in range(n_paths + len(TASKS)):  # Proposition 5: each correction removes a path for good
        s = learner.propose(state, planner, TASKS, rng)
        if s is None:
            break
        key = tuple(int(e) for e in s.path.edges)
        assert key not in shown.setdefault(s.task_index, [])  # a corrected path is never shown again
        q = correct(planner, TASKS[s.task_index], s.path)
        if q is not None:
            shown[s.task_index].append(key)
        state = learner.update(state, s, q)
        if revisit:
            state = learner.revisit(state, planner, TASKS)
    assert state.done and not state.dropped
    if not revisit:
        return  # Algorithm 7 as printed: a task removed early may lose its optimum later (see the module)
    for t in TASKS:  # Err = 0: each task's path under the learned weights is optimal by enumeration
        path = planner.plan(t, state.weights())
        best = min(move_cost(m, w_star, u_star) for m in all_paths(int(t.start.x), int(t.goal.x)))
        assert move_cost([edges[e] for e in path.edges], w_star, u_star) <= best + EPS
    if adversarial:
        assert len(state.corrections) > len(TASKS)  # the slow user really made it work


def test_learned_weights_satisfy_every_correction_and_the_bounds() -> None:
    planner, f, edges = grid3()
    rng = np.random.default_rng(5)
    w_star, u_star = rng.uniform(0, 4, f.n_cells), rng.uniform(1, 3, f.n_motions)
    correct = brute_force_corrector(edges, w_star, u_star, adversarial=True)
    learner = CorrectionsLearner(f, lam=0.5, eps=EPS)
    state = learner.start(len(TASKS))
    for _ in range(6):
        s = learner.propose(state, planner, TASKS, rng)
        if s is None:
            break
        state = learner.update(state, s, correct(planner, TASKS[s.task_index], s.path))
    a, b = learner.rows(state.corrections)
    x = np.concatenate([state.w, state.u])
    assert a.shape[0] == len(state.corrections) > 0
    assert np.all(a @ x <= b + 1e-6) and np.all(state.w >= 0) and np.all(state.u >= 1)
    with pytest.raises(Conflict):
        learner.update(state, s, None)  # an answer to an iteration already answered


def test_naive_learner_changes_only_cell_weights() -> None:
    planner, f, edges = grid3()
    rng = np.random.default_rng(6)
    w_star, u_star = rng.uniform(0, 4, f.n_cells), np.full(f.n_motions, 2.0)
    w_star[4] = 20.0  # the centre is to be avoided: the prior's paths through it get corrected
    correct = brute_force_corrector(edges, w_star, u_star, adversarial=False)
    learner = CorrectionsLearner(f, method="naive")
    state = learner.start(len(TASKS))
    s = learner.propose(state, planner, TASKS, rng)
    while s is not None and (q := correct(planner, TASKS[s.task_index], s.path)) is None:
        state = learner.update(state, s, None)
        s = learner.propose(state, planner, TASKS, rng)
    assert s is not None and q is not None
    state = learner.update(state, s, q)
    assert np.all(state.u == 1.0) and set(np.unique(state.w)) <= {0.5, 1.0, 2.0} and np.any(state.w != 1.0)


def test_a_correction_no_weights_explain_is_set_aside_and_learning_goes_on() -> None:
    planner, f, edges = grid3()
    rng = np.random.default_rng(7)
    w_star, u_star = rng.uniform(0, 4, f.n_cells), np.full(f.n_motions, 2.0)
    w_star[4] = 20.0
    correct = brute_force_corrector(edges, w_star, u_star, adversarial=False)
    learner = CorrectionsLearner(f, lam=0.5, eps=EPS)
    state = learner.start(len(TASKS))
    while not state.corrections:
        s = learner.propose(state, planner, TASKS, rng)
        assert s is not None
        state = learner.update(state, s, correct(planner, TASKS[s.task_index], s.path))
    learned = state.w.copy()
    s = learner.propose(state, planner, TASKS, rng)
    assert s is not None
    state = learner.update(state, s, s.path)  # "corrected" to the very path shown: Q = P
    assert state.dropped == (s.iteration,)
    np.testing.assert_allclose(state.w, learned, atol=1e-6)  # the earlier correction still counts
