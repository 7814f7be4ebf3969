"""Thesis Examples 2 and 3 (Figures 4.3-4.5).

Undirected graph, every edge takes 1 s; constraint 1 on edge s-2, constraint 2 on edge 2-5::

    s ==c1== 2 ==c2== 5 --- 8 --- g
    |        |        |           |
    |        3 ------ 4           |
    |                             |
    a1 - a2 - a3 - a4 - a5 - a6 - a7    (the compliant detour, 8 edges)

P1 = s,2,5,8,g: phi = [1 1], t = 4.  P2 = s,2,3,4,5,8,g: phi = [1 0], t = 6.  P0: t = 8.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.learning.feedback import indifference, preference
from shared.planning import InProcessPlanner
from tests.thesis_example import DETOUR, TASK, V2, V3, V4, V5, V8, G, S, example_planner


@pytest.fixture(scope="module")
def planner() -> InProcessPlanner:
    return example_planner()


def test_paths_of_examples_2_and_3(planner: InProcessPlanner) -> None:
    p1 = planner.plan(TASK, [0.0, 0.0])
    assert p1.states.tolist() == [S, V2, V5, V8, G] and p1.phi.tolist() == [1, 1] and p1.travel_time == 4
    p2 = planner.plan(TASK, [0.0, 3.0])
    assert p2.states.tolist() == [S, V2, V3, V4, V5, V8, G] and p2.phi.tolist() == [1, 0] and p2.travel_time == 6


def test_lemma_2_upper_bound_gives_w_max_8(planner: InProcessPlanner) -> None:
    p_inf = planner.plan(TASK, [np.inf, np.inf])
    assert p_inf.states.tolist() == DETOUR and p_inf.phi.tolist() == [0, 0]
    w_max = p_inf.travel_time
    assert w_max == 8
    p0 = planner.plan(TASK, [w_max, w_max])
    assert p0.states.tolist() == DETOUR and p0.cost == 8


def test_learned_inequalities(planner: InProcessPlanner) -> None:
    p0 = planner.plan(TASK, [8.0, 8.0])
    p1 = planner.plan(TASK, [0.0, 0.0])
    p2 = planner.plan(TASK, [0.0, 3.0])
    first = preference(p1.phi, p1.travel_time, p0.phi, p0.travel_time)  # Example 3: P1 over P0
    assert first.a.tolist() == [[1.0, 1.0]] and first.b.tolist() == [4.0]  # w1 + w2 <= 4
    second = preference(p2.phi, p2.travel_time, p1.phi, p1.travel_time)  # Example 2: P2 over P1
    assert second.a.tolist() == [[0.0, -1.0]] and second.b.tolist() == [-2.0]  # w2 >= 2
    assert second.contains([1.0, 2.5]) and not second.contains([1.0, 1.5])
    strict = preference(p2.phi, p2.travel_time, p1.phi, p1.travel_time, eps=0.1)
    assert not strict.contains([0.0, 2.05]) and strict.contains([0.0, 2.1])
    same = indifference(p1.phi, p1.travel_time, p2.phi, p2.travel_time)
    assert same.contains([0.0, 2.0]) and not same.contains([0.0, 2.5])
    # After both answers, feasible weights (w1 + w2 <= 4, w2 > 2, w >= 0) yield P2's time and phi; on w2 = 2
    # itself P1 and P2 tie (a boundary weight lies in two equivalence regions, thesis 4.2.2).
    assert planner.plan(TASK, [0.0, 2.0]).cost == pytest.approx(6.0)
    for w in ([0.0, 2.1], [1.9, 2.1], [0.0, 4.0], [0.5, 3.0]):
        best = planner.plan(TASK, w)
        assert best.travel_time == 6 and best.phi.tolist() == [1, 0]
