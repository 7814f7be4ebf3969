"""All feedback counts (10.2): a modified specification keeps every earlier answer."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import box

from shared.errors import Conflict, InvalidInput
from shared.learning import session as ls
from shared.learning.corrections.snap import snap
from shared.learning.probabilistic.posterior import accuracy_loglik
from shared.learning.unified import (
    ChoiceFeedback,
    CorrectionFeedback,
    FeedbackLog,
    comparisons,
    correct,
    feasible_set,
    preference_rows,
)
from shared.planning import InProcessPlanner, Pose, Task
from shared.planning.task import PlanResult
from shared.rules.features import FeatureMatrix, feature_matrix
from shared.rules.model import Rule, RuleKind
from tests.shared.learning.floor import ACROSS, BLOCK, floor, spec

EPS = 1e-3
BACK = Task("back", Pose(7.25, 1.25, heading=4), Pose(0.75, 1.25))
SLOW = Rule("slow", RuleKind.SPEED_LIMIT_ZONE, box(2.0, 0.0, 6.0, 4.0), max_speed=0.5)
AVOID = Rule("block", RuleKind.AVOID_ZONE, BLOCK)


def answers(planner: InProcessPlanner) -> list[tuple[int, PlanResult, PlanResult, str | PlanResult]]:
    """Queries (task, A, B) under the old spec with a choice or a correction each."""
    tasks = [ACROSS, BACK]
    d = planner.dim
    out: list[tuple[int, PlanResult, PlanResult, str | PlanResult]] = []
    for i, t in enumerate(tasks):
        a, b = planner.plan(t, np.zeros(d)), planner.plan(t, np.full(d, 50.0))
        out.append((i, a, b, "b"))
        out.append((i, b, planner.plan(t, np.full(d, 5.0)), "same" if i else "a"))
    detour = planner.plan(ACROSS, np.full(d, 500.0))
    out.append((0, out[0][1], out[0][2], detour))  # a correction of the first query's pair
    return out


def items(log: list[tuple[int, PlanResult, PlanResult, str | PlanResult]]) -> list[ChoiceFeedback | CorrectionFeedback]:
    return [
        ChoiceFeedback(a.edges, b.edges, x) if isinstance(x, str) else CorrectionFeedback(x.edges, (a.edges, b.edges))
        for _, a, b, x in log
    ]


def session_rows(
    planner: InProcessPlanner, f: FeatureMatrix, log: list[tuple[int, PlanResult, PlanResult, str | PlanResult]]
) -> ls.SessionState:
    """The same answers folded by the choice session (eq. 4.5 in session.answer) and unified.correct,
    every path re-evaluated as a PlanResult of the new specification's planner."""
    new = InProcessPlanner(planner.graph, f)

    def cand(r: PlanResult) -> ls.Candidate:
        return ls.Candidate(np.zeros(f.dim), new.path_result(r.task_id, r.edges, np.zeros(f.dim)))

    tasks = (ACROSS, BACK)
    cfg = ls.SessionConfig("s", "floor", 2, "h", tasks, {}, "deterministic:minSearch", 20, 0, f.lower, f.upper, EPS)
    state = ls.start(cfg, tuple(cand(planner.plan(t, np.zeros(planner.dim))) for t in tasks))
    for k, (i, a, b, x) in enumerate(log, start=1):
        state = ls.pose_query(state, ls.Query(k, i, cand(a), cand(b)))
        state = ls.answer(state, k, x) if isinstance(x, str) else correct(state, k, cand(x))
    return state


def test_modified_spec_rebuilds_the_feasible_set_from_every_answer() -> None:
    graph = floor()
    old = feature_matrix(graph, spec(SLOW))
    new = feature_matrix(graph, spec(AVOID))  # "slow" removed, "block" added
    planner = InProcessPlanner(graph, old)
    log = answers(planner)
    fb = FeedbackLog(old, graph.edge_duration, EPS)
    for item in items(log):
        fb = fb.add(item)
    rebuilt = fb.modified(new).rows()
    scratch = session_rows(planner, new, log).feasible  # built from scratch on the new features
    assert rebuilt.a.shape == (3 + 2 + 2, new.dim)  # 3 choices, a tie (two rows), a correction (two)
    np.testing.assert_allclose(rebuilt.a, scratch.a, atol=1e-9)
    np.testing.assert_allclose(rebuilt.b, scratch.b, atol=1e-9)
    again = FeedbackLog(new, graph.edge_duration, EPS)
    for item in items(log):
        again = again.add(item)
    np.testing.assert_allclose(again.rows().a, rebuilt.a)  # incremental under the new spec: the same rows
    # the rows really changed: the old and new specifications disagree about these paths
    assert not np.allclose(fb.rows().a[:, : min(old.dim, new.dim)], rebuilt.a[:, : min(old.dim, new.dim)])


def test_a_correction_is_two_comparisons_and_beats_both_paths() -> None:
    graph = floor()
    f = feature_matrix(graph, spec(AVOID))
    planner = InProcessPlanner(graph, f)
    a = planner.plan(ACROSS, np.zeros(f.dim))  # straight through the block
    b = snap(planner, ACROSS, [(4.25, 1.25)], np.zeros(f.dim))  # a dip through the bottom of the block
    q = planner.plan(ACROSS, np.full(f.dim, 100.0))  # around it
    assert q.phi[-1] == 0 < b.phi[-1] and a.phi[-1] > 0
    cs = comparisons([CorrectionFeedback(q.edges, (a.edges, b.edges))], f, graph.edge_duration)
    assert len(cs) == 2 and all(c.better_t == pytest.approx(q.travel_time) for c in cs)
    rows = feasible_set([CorrectionFeedback(q.edges, (a.edges, b.edges))], f, graph.edge_duration, EPS)
    w = np.full(f.dim, 100.0)  # weights for which q is optimal satisfy both rows
    assert rows.contains(w) and not rows.contains(np.zeros(f.dim))
    h = preference_rows(cs)  # the two likelihood terms p^QA, p^QB of a posterior over [w, 1]
    assert h.shape == (2, f.dim + 1)
    assert accuracy_loglik(h, np.append(w, 1.0)[None, :], 0.9)[0] == pytest.approx(2 * np.log(0.9))
    assert accuracy_loglik(h, np.append(np.zeros(f.dim), 1.0)[None, :], 0.9)[0] < 2 * np.log(0.9)


def test_bad_feedback_is_refused() -> None:
    graph = floor()
    f = feature_matrix(graph, spec())
    with pytest.raises(InvalidInput, match="choice"):
        ChoiceFeedback(np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), "c")
    with pytest.raises(InvalidInput, match="shown"):
        CorrectionFeedback(np.zeros(1, dtype=np.int64), ())
    with pytest.raises(InvalidInput, match="edges"):
        feasible_set([ChoiceFeedback(np.array([10**7]), np.array([0]), "a")], f, graph.edge_duration, EPS)
    log = FeedbackLog(f, graph.edge_duration, EPS)
    with pytest.raises(InvalidInput, match="features"):
        log.modified(feature_matrix(floor_small(), spec()))
    planner = InProcessPlanner(graph, f)
    cfg = ls.SessionConfig("s", "f", 1, "h", (ACROSS,), {}, "random", 5, 0, f.lower, f.upper)
    p = planner.plan(ACROSS, np.zeros(f.dim))
    state = ls.start(cfg, (ls.Candidate(np.zeros(f.dim), p),))
    with pytest.raises(Conflict):
        correct(state, 1, ls.Candidate(np.zeros(f.dim), p))  # no query pending


def floor_small():  # type: ignore[no-untyped-def]
    from shared.lattice import LatticeConfig, build_lattice
    from shared.maps.grid import OccupancyGrid

    return build_lattice(OccupancyGrid(np.zeros((20, 20), dtype=np.int8), 0.1), LatticeConfig(footprint_radius_m=0.0))
