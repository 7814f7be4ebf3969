"""The set-cover spanner: a t-spanner within the budget, never below the optimum, and the MKSCS's
fallback where it beats the greedy spanner."""

from __future__ import annotations

import numpy as np
import pytest

from shared.control_sets.cover import _cover_at, cover_spanner
from shared.control_sets.mkscs import solve_mkscs
from shared.control_sets.spanning import greedy_spanner, neighbourhood_graph
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import InvalidInput
from tests.shared.control_sets.tiny import brute_force, offer


@pytest.mark.parametrize("k", [8, 16])
def test_the_cover_stays_within_budget_and_spans_at_its_threshold(small_library: TrajectoryLibrary, k: int) -> None:
    graph = neighbourhood_graph(small_library, [1.0, 0.1, 0.1])
    res = cover_spanner(graph, k)
    assert res is not None
    assert np.bincount(small_library.connections.cls[res.chosen]).max() <= k
    assert res.t_error == pytest.approx(graph.t_error(res.chosen))
    assert 1.0 <= res.t_error <= res.threshold * (1 + 1e-9)


@pytest.mark.parametrize("seed", [10, 58])
def test_no_threshold_below_the_optimum_fits(tiny: TrajectoryLibrary, seed: int) -> None:
    graph = offer(tiny, seed)
    best = brute_force(graph, 4)
    res = cover_spanner(graph, 4)
    assert res is not None and res.t_error >= best * (1 - 1e-12)
    assert _cover_at(graph, best * 0.99, 4) is None
    assert _cover_at(graph, res.threshold, 4) is not None


def test_the_mkscs_falls_back_on_the_better_heuristic(small_library: TrajectoryLibrary) -> None:
    graph = neighbourhood_graph(small_library, [1.0, 0.1, 0.1])
    greedy, cover = greedy_spanner(graph, 16), cover_spanner(graph, 16)
    assert cover is not None and cover.t_error < greedy.t_error  # on this graph the cover is lower
    sol = solve_mkscs(graph, 16, max_variables=10)
    assert sol.status == "too_large" and sol.method == "cover"
    assert sol.t_error == pytest.approx(cover.t_error) and sol.greedy_t_error == pytest.approx(greedy.t_error)
    other = neighbourhood_graph(small_library, [0.5, 0.5, 0.5])  # here the greedy is lower
    sol = solve_mkscs(other, 8, max_variables=10)
    assert sol.method == "greedy" and sol.t_error == pytest.approx(greedy_spanner(other, 8).t_error)
    assert sol.t_error <= sol.cover_t_error


def test_a_budget_below_one_is_refused(small_library: TrajectoryLibrary) -> None:
    graph = neighbourhood_graph(small_library, [1.0, 0.1, 0.1])
    with pytest.raises(InvalidInput, match="at least one"):
        cover_spanner(graph, 0)
