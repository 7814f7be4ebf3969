"""The t-error (eq. 3.1), the greedy spanner and the MKSCS MILP, against brute force on a tiny neighbourhood.

The tiny instance and its brute force are in ``tests/shared/control_sets/tiny.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.control_sets.mkscs import solve_mkscs
from shared.control_sets.spanning import greedy_spanner, neighbourhood_graph
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import InvalidInput
from tests.shared.control_sets.tiny import brute_force, offer


@pytest.mark.parametrize("seed", [10, 58])
def test_the_milp_finds_the_brute_force_optimum(tiny: TrajectoryLibrary, seed: int) -> None:
    graph = offer(tiny, seed)
    for k in (4, 5):
        best = brute_force(graph, k)
        sol = solve_mkscs(graph, k, time_limit_s=30)
        assert np.isfinite(best)
        assert sol.status == "optimal" and sol.gap <= 1e-6
        assert sol.t_error == pytest.approx(best, rel=1e-9)
        assert np.bincount(graph.library.connections.cls[sol.chosen], minlength=2).max() <= k
        assert sol.greedy_t_error >= best * (1 - 1e-12)  # the heuristics: never better
        assert sol.cover_t_error >= best * (1 - 1e-12)


def test_a_budget_that_cannot_reach_every_state_is_refused(tiny: TrajectoryLibrary) -> None:
    graph = offer(tiny, 10)
    assert brute_force(graph, 3) == np.inf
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
