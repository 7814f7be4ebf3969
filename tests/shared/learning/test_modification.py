"""The fold of a modification and of proposed rules (10.2), on the floor lattice."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import box

from shared.contracts.log import ModificationEvent, PathFeatures, ProposalDecisionEvent, ProposalEvent
from shared.errors import Conflict, InvalidInput, NotFound
from shared.learning import modification as mod
from shared.learning import session as ls
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.rules.model import Rule, RuleKind
from tests.shared.learning.floor import ACROSS, BLOCK, floor, spec

SLOW = Rule("slow", RuleKind.SPEED_LIMIT_ZONE, box(2.0, 0.0, 6.0, 4.0), max_speed=0.5)
AVOID = Rule("block", RuleKind.AVOID_ZONE, BLOCK)


def test_carried_weights_keep_continued_constraints_and_start_new_ones_at_their_initial_weight() -> None:
    w = np.array([1.0, 2.0, 3.0])
    out = mod.carry_weights(w, np.array([2, -1, 0]), np.array([9.0, 7.0, 9.0]), np.zeros(3), np.array([2.5, 9.0, 9.0]))
    assert out.tolist() == [2.5, 7.0, 1.0]  # w_3 clipped to the new upper bound


def session_with_answers() -> tuple[ls.SessionState, InProcessPlanner, InProcessPlanner]:
    graph = floor()
    old, new = feature_matrix(graph, spec(SLOW)), feature_matrix(graph, spec(AVOID))
    p1, p2 = InProcessPlanner(graph, old), InProcessPlanner(graph, new)
    cfg = ls.SessionConfig("s", "floor", 1, "h", (ACROSS,), {}, "deterministic:minSearch", 9, 0, old.lower, old.upper)
    state = ls.start(cfg, (ls.Candidate(old.initial_weights(), p1.plan(ACROSS, old.initial_weights())),))

    def cand(w: float) -> ls.Candidate:
        return ls.Candidate(np.full(old.dim, w), p1.plan(ACROSS, np.full(old.dim, w)))

    state = ls.answer(ls.pose_query(state, ls.Query(1, 0, state.best[0], cand(0.0))), 1, "b")
    state = ls.pose_query(state, ls.Query(2, 0, state.best[0], cand(3.0)))
    state = ls.correct(state, 2, cand(500.0))
    return ls.pose_query(state, ls.Query(3, 0, state.best[0], cand(1.0))), p1, p2


def event(state: ls.SessionState, planner: InProcessPlanner) -> ModificationEvent:
    f = planner.features
    paths = [
        PathFeatures(edges=p.edges, travel_time=r.travel_time, phi=r.phi)
        for p in mod.session_paths(state)
        for r in [planner.path_result(p.task_id, p.edges, np.zeros(f.dim))]
    ]
    carry = np.array([0, -1], dtype=np.int64)  # the corner continues, the block is new
    return ModificationEvent(
        spec_version=2, lower=f.lower, upper=f.upper, initial=f.initial_weights(), carry=carry, paths=paths
    )


def test_a_modification_event_moves_every_path_withdraws_the_pending_query_and_rebuilds_the_rows() -> None:
    state, _, p2 = session_with_answers()
    e = event(state, p2)
    moved = ls.fold(state, e)
    assert moved.config.spec_version == 2 and moved.history == (1,) and moved.pending is None
    assert moved.answers == 2 and len(moved.answered) == 2 and len(moved.corrections) == 1
    assert len({p.edges.tobytes() for p in mod.session_paths(state)}) == len(e.paths)
    for c in (*moved.best, *(c for _, c in moved.shown), moved.corrections[0].q):
        assert c.result.phi.shape == (2,) and c.weights.shape == (2,)
        again = p2.path_result("x", c.result.edges, c.weights)
        np.testing.assert_allclose(c.result.phi, again.phi)
        assert c.result.cost == pytest.approx(again.cost)
    rows, owner = mod.rebuild(moved)
    assert owner == (1, 2, 2) == moved.row_answer  # a choice, then a correction of two shown paths
    np.testing.assert_allclose(rows.a, moved.feasible.a)
    assert ls.query_key(moved, 3) == "query:3:1" != ls.query_key(state, 3)  # query 3 is asked again
    unexplained = ls.fold(state, e.model_copy(update={"unexplained": [2]}))
    assert unexplained.row_answer == (1,) and not unexplained.corrections[0].explained


def test_bad_modifications_are_refused() -> None:
    state, _, p2 = session_with_answers()
    e = event(state, p2)
    with pytest.raises(InvalidInput, match="paths"):
        ls.fold(state, e.model_copy(update={"paths": e.paths[1:]}))
    with pytest.raises(InvalidInput, match="carry"):
        ls.fold(state, e.model_copy(update={"carry": np.array([0, 5])}))
    with pytest.raises(InvalidInput, match="modification"):
        ls.fold(state, e.model_copy(update={"carry": np.array([0])}))


def test_proposals_are_recorded_once_and_decided_once() -> None:
    state, _, _ = session_with_answers()
    rule = {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": []}, "properties": {}}
    proposed = ls.fold(state, ProposalEvent(proposal_id=1, iteration=2, rule=rule, weight=0.5, cells=3))
    assert proposed.proposals[0].status == "open"
    with pytest.raises(Conflict):
        ls.fold(proposed, ProposalEvent(proposal_id=1, iteration=2, rule=rule, weight=0.5, cells=3))
    rejected = ls.fold(proposed, ProposalDecisionEvent(proposal_id=1, decision="reject", author="fm"))
    assert rejected.proposals[0].status == "rejected"
    with pytest.raises(Conflict):
        ls.fold(rejected, ProposalDecisionEvent(proposal_id=1, decision="reject"))
    with pytest.raises(NotFound):
        ls.fold(state, ProposalDecisionEvent(proposal_id=7, decision="reject"))
    np.testing.assert_array_equal(rejected.feasible.a, state.feasible.a)  # the correction's rows stay as they were
