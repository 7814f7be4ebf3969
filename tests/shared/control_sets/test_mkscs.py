"""The t-error (eq. 3.1), the greedy spanner and the MKSCS MILP, against brute force on a tiny neighbourhood.

Tiny instance: one speed, box x 1..2, y -1..1 (2 start classes x 48 box states), and of each
class's feasible connections only 6 are offered (a sub-library), so every subset of at most k
per class can be enumerated: 2 x C(6, <= k) subsets.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from shared.control_sets.mkscs import solve_mkscs
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.spanning import NeighbourhoodGraph, greedy_spanner, neighbourhood_graph
from shared.control_sets.trajectories import Family, TrajectoryLibrary, build_library
from shared.errors import InvalidInput

TINY = Neighbourhood(step_m=1.0, speeds_mps=(1.0,), x_cells=(1, 2), y_cells=(-1, 1))
W = [1.0, 0.3, 0.3]


@pytest.fixture(scope="module")
def tiny() -> TrajectoryLibrary:
    return build_library(TINY, Family(tangents=(0.5, 1.0), durations=(1.0, 1.3)))


def _offer(lib: TrajectoryLibrary, seed: int, per_class: int = 6) -> NeighbourhoodGraph:
    rng = np.random.default_rng(seed)
    keep = np.zeros(lib.connections.count, dtype=np.bool_)
    for c in range(lib.neighbourhood.n_classes):
        keep[rng.choice(np.nonzero(lib.usable & (lib.connections.cls == c))[0], per_class, replace=False)] = True
    return neighbourhood_graph(dataclasses.replace(lib, feasible=lib.feasible & keep[:, None]), W)


def _brute_force(graph: NeighbourhoodGraph, k: int) -> float:
    offered = [np.nonzero(np.isfinite(graph.cost) & (graph.library.connections.cls == c))[0] for c in range(2)]
    subsets = [[s for r in range(k + 1) for s in itertools.combinations(ids, r)] for ids in offered]
    best = np.inf
    for a in subsets[0]:
        for b in subsets[1]:
            chosen = np.zeros(graph.cost.shape[0], dtype=np.bool_)
            chosen[list(a) + list(b)] = True
            best = min(best, graph.t_error(chosen))
    return best


@pytest.mark.parametrize("seed", [10, 58])
def test_the_milp_finds_the_brute_force_optimum(tiny: TrajectoryLibrary, seed: int) -> None:
    graph = _offer(tiny, seed)
    for k in (4, 5):
        best = _brute_force(graph, k)
        sol = solve_mkscs(graph, k, time_limit_s=30)
        assert np.isfinite(best)
        assert sol.status == "optimal" and sol.gap <= 1e-6
        assert sol.t_error == pytest.approx(best, rel=1e-9)
        assert np.bincount(graph.library.connections.cls[sol.chosen], minlength=2).max() <= k
        assert sol.greedy_t_error >= best * (1 - 1e-12)  # the greedy is a heuristic: never better


def test_a_budget_that_cannot_reach_every_state_is_refused(tiny: TrajectoryLibrary) -> None:
    graph = _offer(tiny, 10)
    assert _brute_force(graph, 3) == np.inf
    with pytest.raises(InvalidInput, match="reaches every state"):
        solve_mkscs(graph, 3, time_limit_s=10)


def test_all_connections_have_t_error_one_and_fewer_never_less(small_library: TrajectoryLibrary) -> None:
    graph = neighbourhood_graph(small_library, [0.5, 0.5, 0.5])
    usable = np.isfinite(graph.cost)
    assert graph.t_error(usable) == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    subset = usable & (rng.random(usable.size) < 0.7)
    smaller = subset & (rng.random(usable.size) < 0.9)
    assert 1.0 <= graph.t_error(subset) <= graph.t_error(smaller)
    assert graph.t_error(np.zeros_like(usable)) == np.inf


def test_the_reference_costs_are_shortest_paths_no_costlier_than_direct_trajectories(
    small_library: TrajectoryLibrary,
) -> None:
    graph = neighbourhood_graph(small_library, [0.1, 1.0, 1.0])
    conns = small_library.connections
    direct = graph.cost
    ref = graph.reference[conns.cls, graph.n_starts + conns.target]
    ok = np.isfinite(direct)
    assert bool((ref[ok] <= direct[ok] * (1 + 1e-12)).all())
    assert bool((ref[ok] < direct[ok] * (1 - 1e-6)).any())  # where concatenations beat the direct trajectory


def test_the_greedy_stays_within_budget_and_its_threshold(small_library: TrajectoryLibrary) -> None:
    graph = neighbourhood_graph(small_library, [1.0, 0.1, 0.1])
    small, large = greedy_spanner(graph, 8), None
    large = greedy_spanner(graph, 16, upper=small.threshold)
    for res, k in ((small, 8), (large, 16)):
        assert np.bincount(small_library.connections.cls[res.chosen]).max() <= k
        assert res.t_error == pytest.approx(graph.t_error(res.chosen))
        assert res.t_error <= res.threshold * (1 + 1e-9)
    assert large.t_error <= small.t_error


def test_a_program_above_the_size_cap_returns_the_greedy_set(small_library: TrajectoryLibrary) -> None:
    graph = neighbourhood_graph(small_library, [0.5, 0.5, 0.5])
    sol = solve_mkscs(graph, 8, max_variables=10)
    assert sol.method == "greedy" and sol.status == "too_large" and sol.variables > 10
    assert sol.t_error == pytest.approx(sol.greedy_t_error)
