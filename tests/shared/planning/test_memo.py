from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from shared.lattice.graph import MotionGraph
from shared.planning import InProcessPlanner, Pose, Task
from shared.planning.memo import MemoPlanner, PlanMemo, memo_key
from shared.planning.task import PlanResult
from shared.rules.features import explicit_feature_matrix


def _planner(memo: int) -> InProcessPlanner:
    # 0 -> 1 -> 3 (fast, breaks rule 0) and 0 -> 2 -> 3 (slow, clean)
    graph, order = MotionGraph.from_edges(4, [0, 1, 0, 2], [1, 3, 2, 3], [1.0, 1.0, 2.0, 2.0])
    phi = np.array([[1.0], [0.0], [0.0], [0.0]])[order]
    return InProcessPlanner(graph, explicit_feature_matrix(phi, np.ones(1), graph.edge_duration), memo=memo)


TASKS = [Task("a", Pose(0, 0), Pose(3, 0)), Task("b", Pose(0, 0), Pose(3, 0))]


def test_a_memo_returns_what_planning_afresh_returns_and_counts_its_hits() -> None:
    fresh, memo = _planner(0), _planner(8)
    weights = np.array([[0.5], [5.0], [0.5]])
    for _ in range(2):
        got = memo.plan_batch(TASKS, weights)
        want = fresh.plan_batch(TASKS, weights)
        for row_g, row_w in zip(got, want, strict=True):
            for g, w in zip(row_g, row_w, strict=True):
                assert g.task_id == w.task_id
                assert g.cost == pytest.approx(w.cost)
                assert np.array_equal(g.edges, w.edges)
    # two distinct weights; task "b" has task "a"'s ends, so only 2 searches ever ran
    assert len(memo.memo) == 2
    assert memo.memo.misses == 2 and memo.memo.hits == 10  # 12 lookups
    assert [r.cost for r in got[1]] == pytest.approx([4.0, 4.0])  # w = 5 takes the clean detour


def test_stored_paths_are_read_only() -> None:
    planner = _planner(4)
    res = planner.plan_batch(TASKS[:1], np.array([[0.5]]))[0][0]
    with pytest.raises(ValueError):
        res.phi[0] = 0.0


def test_the_least_recently_used_entry_goes_first_and_zero_disables() -> None:
    memo = PlanMemo(2)
    planner = _planner(0)
    results = [planner.plan_batch(TASKS[:1], np.array([[w]]))[0][0] for w in (0.1, 0.2, 0.3)]
    keys = [memo_key(np.array([0]), np.array([3]), np.array([w])) for w in (0.1, 0.2, 0.3)]
    memo.put(keys[0], results[0])
    memo.put(keys[1], results[1])
    assert memo.get(keys[0], "a") is not None  # 0 is now the most recent
    memo.put(keys[2], results[2])
    assert memo.get(keys[1], "a") is None and memo.get(keys[0], "a") is not None
    off = PlanMemo(0)
    off.put(keys[0], results[0])
    assert off.get(keys[0], "a") is None and len(off) == 0


def test_the_key_tells_apart_ends_and_weights_but_not_the_sign_of_zero() -> None:
    s, t = np.array([0, 1]), np.array([3])
    assert memo_key(s, t, np.array([0.0])) == memo_key(s, t, np.array([-0.0]))
    assert memo_key(s, t, np.array([1.0])) != memo_key(s, t, np.array([1.0 + 1e-15]))
    assert memo_key(np.array([0]), np.array([1, 3]), np.array([1.0])) != memo_key(s, t, np.array([1.0]))


class Counting:
    """A planner that records the (task id, weight) pairs it was asked for."""

    def __init__(self, inner: InProcessPlanner) -> None:
        self.inner, self.asked, self.calls = inner, [], 0

    @property
    def dim(self) -> int:
        return self.inner.dim

    def plan_batch(self, tasks: list[Task], weights: np.ndarray) -> list[list[PlanResult]]:
        self.calls += 1
        self.asked += [(t.task_id, float(w[0])) for w in weights for t in tasks]
        return self.inner.plan_batch(tasks, weights)


def test_a_memo_planner_asks_only_for_the_pairs_it_lacks_and_returns_what_planning_returns() -> None:
    fresh = _planner(0)
    inner = Counting(_planner(0))
    planner = MemoPlanner(inner, PlanMemo(16), b"spec@1")
    first = planner.plan_batch(TASKS[:1], np.array([[0.5], [5.0]]))
    assert inner.asked == [("a", 0.5), ("a", 5.0)] and inner.calls == 1  # all new: one call
    c = Task("c", Pose(1, 0), Pose(3, 0))
    got = planner.plan_batch([TASKS[1], c], np.array([[5.0], [0.5], [7.0]]))
    # "b" has "a"'s poses: known for 5.0 and 0.5; "c" is new for all three rows, "b" only for 7.0
    assert inner.asked[2:] == [("c", 5.0), ("c", 0.5), ("b", 7.0), ("c", 7.0)] and inner.calls == 3
    want = fresh.plan_batch([TASKS[1], c], np.array([[5.0], [0.5], [7.0]]))
    for row_g, row_w in zip(got, want, strict=True):
        for g, w in zip(row_g, row_w, strict=True):
            assert g.task_id == w.task_id and np.array_equal(g.edges, w.edges) and g.cost == pytest.approx(w.cost)
    assert first[1][0].cost == pytest.approx(4.0)  # w = 5 takes the clean detour


def test_a_memo_planner_keeps_scopes_apart() -> None:
    memo = PlanMemo(16)
    one, other = Counting(_planner(0)), Counting(_planner(0))
    MemoPlanner(one, memo, b"spec@1").plan_batch(TASKS[:1], np.array([[0.5]]))
    MemoPlanner(other, memo, b"spec@2").plan_batch(TASKS[:1], np.array([[0.5]]))
    MemoPlanner(one, memo, b"spec@1").plan_batch(TASKS[:1], np.array([[0.5]]))
    assert (one.calls, other.calls) == (1, 1)
    memo.clear()
    MemoPlanner(one, memo, b"spec@1").plan_batch(TASKS[:1], np.array([[0.5]]))
    assert one.calls == 2


def test_a_pair_asked_twice_in_one_batch_is_planned_once() -> None:
    inner = Counting(_planner(0))
    got = MemoPlanner(inner, PlanMemo(16), b"s").plan_batch(TASKS, np.array([[0.5], [0.5]]))
    assert inner.asked == [("a", 0.5)]  # "b" has "a"'s poses
    assert [[r.task_id for r in row] for row in got] == [["a", "b"], ["a", "b"]]
    assert np.array_equal(got[1][1].edges, got[0][0].edges)


def test_a_path_untouched_by_raised_weights_is_carried_over_and_others_are_searched() -> None:
    """``w >= w0`` and ``(w - w0) . phi(P) = 0`` keep ``P`` optimal: the memo answers without a search."""
    asked: list[float] = []
    base = _planner(0)
    inner = base.plan_batch

    def counting(tasks: Any, weights: np.ndarray) -> Any:
        asked.extend(float(w[0]) for w in np.atleast_2d(weights) for _ in tasks)
        return inner(tasks, weights)

    base.plan_batch = counting  # type: ignore[method-assign]
    memo = PlanMemo(8)
    planner = MemoPlanner(base, memo, b"scope", monotone=True)
    slow = planner.plan_batch(TASKS[:1], np.array([[5.0]]))[0][0]  # the clean detour: phi = 0
    carried = planner.plan_batch(TASKS[:1], np.array([[9.0]]))[0][0]  # raised: the detour stays optimal
    assert asked == [5.0] and memo.carried == 1
    assert np.array_equal(carried.edges, slow.edges) and carried.cost == pytest.approx(4.0)
    fast = planner.plan_batch(TASKS[:1], np.array([[0.5]]))[0][0]  # lowered: searched
    assert asked == [5.0, 0.5] and fast.cost == pytest.approx(2.5)
    planner.plan_batch(TASKS[:1], np.array([[0.7]]))  # raised, but the fast path breaks the rule: searched
    assert asked == [5.0, 0.5, 0.7]
    plain = MemoPlanner(base, PlanMemo(8), b"scope")  # not monotone (a cost map): never carried
    plain.plan_batch(TASKS[:1], np.array([[5.0]]))
    plain.plan_batch(TASKS[:1], np.array([[9.0]]))
    assert asked[-2:] == [5.0, 9.0]
    for w in (9.0, 0.7, 0.5):
        want = _planner(0).plan_batch(TASKS[:1], np.array([[w]]))[0][0]
        got = planner.plan_batch(TASKS[:1], np.array([[w]]))[0][0]
        assert got.cost == pytest.approx(want.cost) and np.array_equal(got.edges, want.edges)
