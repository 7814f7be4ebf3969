"""Thesis 8.3 set-up: the environments, and one trial on a small neighbourhood (x 1..2, y -1..1)."""

from __future__ import annotations

import numpy as np
import pytest

from shared.control_sets.demonstrations import DRIVERS
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.trajectories import Family, build_library
from shared.experiments.control_sets import Experiment, Setup, TrialResult, environments

TINY3 = Neighbourhood(step_m=1.0, speeds_mps=(0.5, 1.0, 1.5), x_cells=(1, 2), y_cells=(-1, 1))


@pytest.fixture(scope="module")
def experiment() -> Experiment:
    setup = Setup(trials=1, ks=(6, 20), samples=3, milp_seconds=1.0, milp_max_variables=1)
    return Experiment(setup, build_library(TINY3, Family(tangents=(0.5, 1.0), durations=(0.9, 1.0, 1.3))))


def test_the_environments_have_5400_states_before_obstacles_and_free_tasks() -> None:
    envs = environments()
    assert [e.name for e in envs] == ["training", "test-1", "test-2"]
    for env in envs:
        assert (env.grid.width_m, env.grid.height_m) == (15.0, 15.0)
        assert len(env.tasks) == 3
        blocked = env.grid.inflated_blocked_mask(0.3)
        for t in env.tasks:
            for p in (t.start, t.goal):
                row, col = env.grid.world_to_cell(p.x, p.y)
                assert not blocked[row, col]
    nb = Neighbourhood()
    assert 15 * 15 * nb.states_per_position == 5400


def test_a_trial_plans_every_task_with_every_set(experiment: Experiment) -> None:
    res: TrialResult = experiment.trial(DRIVERS[1], 0)
    assert len(res.demonstrations) == 3 and len(res.sets) == 2 * 2
    assert len(res.tasks) == 2 * 3 * 3 * 3  # methods x environments x tasks x (B and two k)
    by = {(r["method"], r["environment"], r["task"], r["k"]): r for r in res.tasks}
    for (method, env, task, k), r in by.items():
        if k == 20:
            assert 0 < r["edges"] < by[(method, env, task, 0)]["edges"]
            assert r["error"] > 0.9 and r["plan_ms"] >= 0.0
    # 6 connections per start cannot reach every box state of this neighbourhood: recorded, not planned
    assert {r["error"] for r in res.tasks if r["k"] == 6} == {np.inf}
    assert {(s["k"], s["solver"]) for s in res.sets if s["k"] == 6} == {(6, "none")}
    for s in (s for s in res.sets if s["k"] == 20):  # the MILP is not tried: the lower heuristic's set
        assert s["solver"] == ("cover" if s["cover_t_error"] < s["greedy_t_error"] else "greedy")
        assert s["t_error"] == min(s["greedy_t_error"], s["cover_t_error"])
    assert 0.0 <= res.estimate["weight_error"] <= 1.0 and len(res.estimate["w_hat"]) == 3


def test_the_users_own_weights_make_the_full_set_error_exactly_one(experiment: Experiment) -> None:
    user = DRIVERS[0]
    out = TrialResult()
    experiment._method(out, user, 0, "own", np.asarray(user.weights))
    full = [r["error"] for r in out.tasks if r["k"] == 0]
    assert len(full) == 9 and np.allclose(full, 1.0)
    assert all(r["error"] >= 1.0 - 1e-9 for r in out.tasks)
