"""Choices, corrections and modifications in one session of every strategy (thesis 10.2), in memory.

The floor of tests/shared/learning/floor.py with two versions of its spec: version 1 has the
corner, a speed limit over the middle and a one-way lane along the top; version 2 drops the
speed limit and adds avoid zones on the block and on the strip below it. The operator judges
by version 2 (it minds the corner, the block and the strip) whatever it is shown: it chooses
under version 1 until neither shown path is its optimum, corrects that query with its
optimum, chooses once more, and the session continues under version 2: every answer is kept,
and the learned rows equal the ones built from scratch from the same paths under version 2.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
import shapely
import shapely.geometry
from shapely.geometry import box

from shared.contracts.common import LatticeSettings
from shared.contracts.learner import CorrectionMsg
from shared.contracts.store import SpecVersionMsg
from shared.errors import Conflict, InvalidInput
from shared.learning.unified import ChoiceFeedback, CorrectionFeedback, Feedback, feasible_set
from shared.planning import Pose, Task
from shared.planning.task import PlanResult
from shared.rules.model import Rule, RuleKind
from shared.sessions.feedback import check_rules
from shared.sessions.service import SessionService
from tests.shared.learning.floor import ACROSS, BLOCK, CORNER, floor
from tests.shared.sessions.floor_world import LATTICE, FloorWorld, create

SLOW = Rule("slow", RuleKind.SPEED_LIMIT_ZONE, box(2.0, 0.0, 6.0, 4.0), max_speed=0.5)
AVOID = Rule("block", RuleKind.AVOID_ZONE, BLOCK)
STRIP = Rule("strip", RuleKind.AVOID_ZONE, box(2.0, 0.0, 6.0, 1.0))
LANE = Rule("lane", RuleKind.ONE_WAY_ROAD, box(0.0, 3.0, 8.0, 4.0), direction=(1.0, 0.0))
MINDS = {"corner": 5.0, "block": 8.0, "strip": 8.0}  # the operator's seconds per violating edge
BACK = Task("back", Pose(7.25, 1.25, heading=4), Pose(0.75, 1.25))
FloatArray = npt.NDArray[np.float64]
STRATEGIES = ("deterministic", "random", "merr", "regret", "regret-incremental", "mvr", "entropy")
VIA = np.array([[2.5, 2.0]])  # a via-point left of the block


def world() -> FloorWorld:
    w = FloorWorld()
    w.specs.add("floor", [CORNER, SLOW, LANE])
    w.specs.add("floor", [CORNER, AVOID, STRIP, LANE])
    return w


def feedback_of(svc: SessionService, sid: str) -> list[Feedback]:
    """Every answer of the session as paths (edges), in answer order."""
    state = svc._runtime(sid).state
    fixes = {c.iteration: c for c in state.corrections}
    out: list[Feedback] = []
    for it, (_, a, b, choice) in enumerate(state.answered, start=1):
        if choice == "correct":
            out.append(CorrectionFeedback(fixes[it].q.result.edges, tuple(s.result.edges for s in fixes[it].shown)))
        else:
            out.append(ChoiceFeedback(a.result.edges, b.result.edges, choice))
    return out


class Operator:
    """A deterministic operator with the weights :data:`MINDS` of version 2's rules, whatever version it
    is shown: it judges paths by their version-2 features."""

    def __init__(self, w: FloorWorld) -> None:
        self.planner = w.planners.planner("floor", 2)
        table = self.planner.constraints().constraints
        self.w = np.array([MINDS.get(c.rule_id, 0.0) for c in table])

    def cost(self, edges: list[int] | npt.NDArray[np.int64], task: Task) -> float:
        r = self.planner.planner.path_result(task.task_id, np.asarray(edges, dtype=np.int64), self.w)
        return float(r.cost)

    def choose(self, svc: SessionService, sid: str) -> str:
        q = svc._runtime(sid).state.pending
        assert q is not None and not q.single
        task = svc._runtime(sid).state.config.tasks[q.task_index]
        ca, cb = self.cost(q.a.result.edges, task), self.cost(q.b.result.edges, task)
        return "same" if abs(ca - cb) < 1e-6 else "a" if ca < cb else "b"

    def optimum(self, task: Task) -> PlanResult:
        return self.planner.plan_batch([task], self.w[None, :])[0][0]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_a_modification_keeps_every_answer_and_rebuilds_what_was_learned(strategy: str) -> None:
    w = world()
    svc = w.service()
    op = Operator(w)
    sid = create(svc, "floor", [ACROSS, BACK], strategy, budget=8, seed=1, spec_version=1).session_id
    fixed = None
    for it in range(1, 6):  # choices until neither path shown is its optimum: then it corrects; one choice more
        q = svc._runtime(sid).state.pending
        assert q is not None and q.iteration == it
        task = svc._runtime(sid).state.config.tasks[q.task_index]
        best = op.optimum(task)  # around the block, which version 1 does not know
        if fixed is None and op.cost(best.edges, task) < min(op.cost(p.result.edges, task) for p in q.paths) - 1e-6:
            fixed = (it, q.task_index)
            assert svc.feedback.correct(sid, it, CorrectionMsg(edges=best.edges)).corrections == [it]
            continue
        svc.answer(sid, it, op.choose(svc, sid))
        if fixed is not None:
            break
    assert fixed is not None
    before = svc._runtime(sid).state
    answered = before.answers

    view = svc.feedback.modify(sid, 2, "ann")
    state = svc._runtime(sid).state
    f2 = op.planner.planner.features
    assert view.spec_version == 2 and view.versions == [1, 2]
    assert view.iteration == answered and view.corrections == [fixed[0]] and len(state.answered) == answered
    assert all(c.explained for c in state.corrections)  # version 2 explains the correction
    scratch = feasible_set(feedback_of(svc, sid), f2, floor().edge_duration, state.config.eps)
    assert scratch.a.shape[0] == state.feasible.a.shape[0] >= 3
    np.testing.assert_allclose(state.feasible.a, scratch.a, atol=1e-9)
    np.testing.assert_allclose(state.feasible.b, scratch.b, atol=1e-9)
    assert state.feasible.contains(op.w, tol=1e-6)  # the operator's weights satisfy every answer
    assert np.array_equal(state.best[fixed[1]].result.edges, before.best[fixed[1]].result.edges)  # same paths
    # the next query and what the strategy reports are under version 2
    assert len(view.estimate) == f2.dim and len(view.best[0].phi) == f2.dim
    if view.posterior is not None:
        assert len(view.posterior.mean) == f2.dim
    answers = answered
    if view.pending is not None:
        assert len(view.pending.a.phi) == f2.dim
        view = svc.answer(sid, answered + 1, op.choose(svc, sid))
        answers += 1
    else:  # every path the strategy finds under version 2 was shown already
        assert view.ended_because is not None and "no new path" in view.ended_because
    # a restarted service folds the log to the same state
    again = w.service()
    assert again.replay() == 1
    replayed = again._runtime(sid).state
    assert replayed.config.spec_version == 2 and replayed.answers == answers
    np.testing.assert_allclose(replayed.feasible.a, svc._runtime(sid).state.feasible.a)
    np.testing.assert_allclose(replayed.feasible.b, svc._runtime(sid).state.feasible.b)


def test_a_correction_is_snapped_previewed_and_sent_as_previewed() -> None:
    w = world()
    svc = w.service()
    view = create(svc, "floor", [ACROSS], "deterministic", budget=4, seed=2, spec_version=2)
    sid = view.session_id
    events = len(w.log.read(sid))
    preview = svc.feedback.preview(sid, 1, CorrectionMsg(via=VIA))
    assert len(w.log.read(sid)) == events  # nothing changed
    assert preview.path.travel_time > 0 and preview.edges
    xy = np.array(preview.path.poses)[:, :2]
    assert np.hypot(*(xy - VIA[0]).T).min() <= 0.5  # through the lattice position nearest the via-point
    view = svc.feedback.correct(sid, 1, CorrectionMsg(edges=np.array(preview.edges)))
    assert view.corrections == [1] and view.best[0].travel_time == pytest.approx(preview.path.travel_time)
    assert svc._runtime(sid).state.corrections[0].explained == preview.explained
    assert w.out.paths[-1][0] == "r1" and "corrected" in w.out.paths[-1][3]  # the robot drives the correction
    assert svc.feedback.correct(sid, 1, CorrectionMsg(edges=np.array(preview.edges))).iteration == 1  # a retry
    with pytest.raises(Conflict):
        svc.answer(sid, 1, "a")  # query 1 was corrected
    q = view.pending
    assert q is not None
    with pytest.raises(InvalidInput, match="correction"):  # a shown path is no correction
        svc.feedback.correct(
            sid, q.iteration, CorrectionMsg(edges=np.array(svc._runtime(sid).state.pending.a.result.edges))
        )  # type: ignore[union-attr]
    with pytest.raises(InvalidInput, match="edges"):
        svc.feedback.correct(sid, q.iteration, CorrectionMsg(edges=np.array(preview.edges[1:])))  # not from the start
    with pytest.raises(InvalidInput, match="correction"):
        svc.feedback.preview(sid, q.iteration, CorrectionMsg(via=VIA, edges=np.array(preview.edges)))
    with pytest.raises(InvalidInput, match="choice"):
        svc.answer(sid, q.iteration, "fine")  # two paths are shown: choose or correct
    with pytest.raises(InvalidInput, match=r"^via: expected 1 to 500 points \[x, y\] in metres, got '?0 points"):
        svc.feedback.preview(sid, q.iteration, CorrectionMsg(via=np.zeros((0, 2))))  # it said "got [0, 2]"


def test_a_modification_onto_another_lattice_is_refused_and_changes_nothing() -> None:
    w = world()
    other = LatticeSettings(**{**LATTICE.model_dump(), "step_m": 0.25})
    w.specs.add("floor", [CORNER], lattice=other)  # version 3
    svc = w.service()
    sid = create(svc, "floor", [ACROSS], "deterministic", budget=4, seed=2, spec_version=1).session_id
    events = len(w.log.read(sid))
    with pytest.raises(InvalidInput, match="lattice"):
        svc.feedback.modify(sid, 3, "ann")
    assert len(w.log.read(sid)) == events and svc.status(sid).spec_version == 1
    same = svc.feedback.modify(sid, 1, "ann")  # the version it runs under: nothing to do
    assert same.versions == [1] and len(w.log.read(sid)) == events


def proposal_world() -> tuple[FloorWorld, SessionService, str, PlanResult]:
    """Version 1 knows nothing of the block; the operator avoids it and corrects query 1 around it."""
    w = FloorWorld()
    high = Rule("lane", RuleKind.ONE_WAY_ROAD, box(0.0, 3.5, 8.0, 4.0), direction=(1.0, 0.0))  # above Q
    w.specs.add("floor", [CORNER, high])
    w.specs.add("truth", [CORNER, high, AVOID])  # what the operator has in mind, on the same lattice
    svc = w.service()
    sid = create(svc, "floor", [ACROSS], "deterministic", budget=6, seed=2).session_id
    truth = w.planners.planner("truth", 1)
    around = truth.plan_batch([ACROSS], np.array([[5.0, 0.0, 0.0, 50.0]]))[0][0]
    assert not shapely.intersects_xy(BLOCK, *np.asarray(around.poses)[:, :2].T).any()
    return w, svc, sid, around


def test_an_unexplained_correction_proposes_a_rule_and_accepting_it_continues_under_a_new_version() -> None:
    w, svc, sid, around = proposal_world()
    view = svc.feedback.correct(sid, 1, CorrectionMsg(edges=around.edges))
    state = svc._runtime(sid).state
    assert not state.corrections[0].explained and state.feasible.a.shape[0] == 0  # its rows wait
    [p] = view.proposals
    assert p.status == "open" and p.iteration == 1 and p.weight > 0 and p.rule["properties"]["kind"] == "avoid_zone"
    zone = shapely.geometry.shape(p.rule["geometry"])
    assert zone.intersects(BLOCK)  # the cells the correction avoided
    assert view.pending is not None and view.pending.iteration == 2

    view = svc.feedback.decide(sid, 1, "accept", "fm")
    v2 = w.specs.version("floor", 2)
    assert v2.parent == 1 and v2.weights is None and len(v2.geojson["features"]) == 3 and v2.author == "fm"
    assert view.spec_version == 2 and view.versions == [1, 2] and view.proposals[0].status == "accepted"
    assert view.proposals[0].spec_version == 2
    state = svc._runtime(sid).state
    assert state.corrections[0].explained and state.feasible.a.shape[0] == 2  # now Q over A and Q over B count
    assert view.best[0].travel_time == pytest.approx(around.travel_time)  # the robots' path is the correction
    with pytest.raises(Conflict):
        svc.feedback.decide(sid, 1, "reject", "fm")
    again = w.service()
    again.replay()
    assert again.status(sid).proposals[0].status == "accepted" and again.status(sid).spec_version == 2


def test_a_proposed_rule_can_be_edited_or_rejected() -> None:
    w, svc, sid, around = proposal_world()
    svc.feedback.correct(sid, 1, CorrectionMsg(edges=around.edges))
    with pytest.raises(InvalidInput, match="rule"):
        svc.feedback.decide(sid, 1, "edit", "fm")  # editing needs the edited rule
    bowtie = {"type": "Polygon", "coordinates": [[[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]]}
    with pytest.raises(InvalidInput, match=r"rule\.geometry"):
        svc.feedback.decide(
            sid, 1, "edit", "fm", {"type": "Feature", "geometry": bowtie, "properties": {"kind": "avoid_zone"}}
        )
    assert len(w.specs.versions["floor"]) == 1  # nothing written
    taken = str(w.specs.version("floor", 1).geojson["features"][0]["id"])
    clash = {
        "type": "Feature",
        "id": taken,
        "geometry": shapely.geometry.mapping(BLOCK),
        "properties": {"kind": "avoid_zone"},
    }
    with pytest.raises(InvalidInput, match=rf"^rule\.id: expected an id no rule of floor version 1 has, got '?{taken}"):
        svc.feedback.decide(sid, 1, "edit", "fm", clash)  # it was named features[n].id by the store
    assert len(w.specs.versions["floor"]) == 1
    edited = {
        "type": "Feature",
        "id": "block",
        "geometry": shapely.geometry.mapping(BLOCK),
        "properties": {"kind": "avoid_zone"},
    }
    view = svc.feedback.decide(sid, 1, "edit", "fm", edited)
    assert view.proposals[0].status == "edited" and view.spec_version == 2
    assert w.specs.version("floor", 2).geojson["features"][-1]["id"] == "block"

    w, svc, sid, around = proposal_world()
    svc.feedback.correct(sid, 1, CorrectionMsg(edges=around.edges))
    view = svc.feedback.decide(sid, 1, "reject", "fm")
    assert view.proposals[0].status == "rejected" and view.spec_version == 1 and len(w.specs.versions["floor"]) == 1
    assert not svc._runtime(sid).state.corrections[0].explained  # kept, still waiting for a modification


def test_a_version_is_checked_on_its_rules_before_it_is_written() -> None:
    def version(features: str) -> SpecVersionMsg:
        settings = LATTICE.model_copy(update={"features": features})
        return SpecVersionMsg(
            spec_id="open", version=3, parent=2, map_hash="m", author="a", message="", created_at="t",
            geojson={}, weights=None, lattice=settings,
        )  # fmt: skip

    by_time, in_metres = version("time"), version("length")
    check_rules(["c"], by_time, cells_session=False, field="geojson", got="1 constraint")
    with pytest.raises(InvalidInput, match="geojson: expected a version with at least one rule to learn"):
        check_rules([], by_time, cells_session=False, field="geojson", got="0 constraints")
    check_rules([], by_time, cells_session=True, field="geojson", got="0 constraints")  # a cost map needs no rules
    check_rules(["c"], in_metres, cells_session=True, field="geojson", got="1 constraint")
    with pytest.raises(InvalidInput, match="geojson: expected for the corrections strategy"):
        check_rules(["c"], by_time, cells_session=True, field="geojson", got="1 constraint")
