"""The session application with in-memory ports, on thesis Fig. 4.3 (tests/thesis_example.py).

The ports are the smallest honest implementations: an event log with idempotency keys, a
spec source with linear versions, the in-process planner behind the planner port, robots and a
notifier that record what they get.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from shared.contracts.common import LatticeSettings, TaskMsg
from shared.contracts.learner import SessionCreate
from shared.contracts.store import AssignmentMsg
from shared.errors import Conflict, InvalidInput, NotFound
from shared.lattice.config import LatticeConfig
from shared.lattice.graph import MotionGraph
from shared.planning import InProcessPlanner
from shared.rules.features import explicit_feature_matrix
from shared.rules.model import Spec
from shared.sessions import settled as settled_module
from shared.sessions import views
from shared.sessions.fleet import version_weights
from shared.sessions.local import LocalPlanner
from shared.sessions.memory import World
from tests.thesis_example import TASK, example_session_planner

LAT = LatticeSettings.of(LatticeConfig())


def rule_free_planner() -> LocalPlanner:
    g, _ = MotionGraph.from_edges(2, [0], [1], np.ones(1))
    features = explicit_feature_matrix(np.zeros((1, 0)), np.zeros(0), g.edge_duration)
    return LocalPlanner(InProcessPlanner(g, features), Spec(()), map_hash="0" * 64, lattice=LAT)


@pytest.fixture
def world() -> World:
    w = World()
    w.specs.add("fig")
    w.planners["fig"] = example_session_planner()
    return w


def req(**changes: Any) -> SessionCreate:
    base: dict[str, Any] = {
        "session_id": "s1",
        "spec_id": "fig",
        "tasks": [TaskMsg.of(TASK)],
        "robots": {TASK.task_id: ["r1"]},
        "strategy": "deterministic",
        "budget": 4,
        "publish": "at once",  # answers count at once; the confirmation policy has tests of its own
    }
    return SessionCreate(**{**base, **changes})


def test_a_session_starts_with_every_rule_obeyed_and_its_first_query_logged(world: World) -> None:
    view = world.service().create(req())
    assert view.pending is not None and view.pending.iteration == 1 and view.iteration == 0
    assert view.params == {
        "budget": 4,
        "seed": 0,
        "policy": "ruleSearch",
        "subset": 5,
        "eps": 0.001,
        "publish": "at once",
    }
    assert [k for k, _ in world.log.read("s1")] == ["created", "query"]
    [(robot, version, path, reason)] = world.out.paths
    assert (robot, version) == ("r1", 1) and path.travel_time == 8.0 and "every rule obeyed" in reason
    assert [n.what for n in world.out.notices] == ["created"] and world.out.notices[0].view == view
    assert view.intervals is None  # intervals only when asked for


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"strategy": "bayes"}, "strategy"),
        ({"strategy": "merr", "policy": "minSearch"}, "policy"),
        ({"strategy": "merr", "p_hat": 0.5}, "p_hat"),
        ({"strategy": "merr", "p_hat": 0.0}, "p_hat"),  # never silently replaced by the default
        ({"eps": -1.0}, "eps"),
        ({"robots": {"no-task": ["r1"]}}, "robots"),
        ({"tasks": [TaskMsg.of(TASK), TaskMsg.of(TASK)]}, "tasks"),
    ],
)
def test_bad_requests_are_refused_before_anything_is_written(world: World, changes: dict[str, Any], field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        world.service().create(req(**changes))
    assert err.value.field == field
    assert world.log.logs == {} and world.out.paths == [] and world.out.notices == []


def test_a_specification_without_rules_cannot_be_learned(world: World) -> None:
    world.specs.add("empty")
    world.planners["empty"] = rule_free_planner()
    with pytest.raises(InvalidInput, match="at least one rule"):
        world.service().create(req(spec_id="empty"))
    assert world.log.logs == {}


def test_answers_are_logged_before_they_act_and_a_retry_is_not_applied_twice(world: World) -> None:
    svc = world.service()
    first = svc.create(req())
    assert first.pending is not None
    after = svc.answer("s1", 1, "b")
    assert after.iteration == 1 and after.pending is not None and after.pending.iteration == 2
    assert after.best[0].travel_time == first.pending.b.travel_time
    assert [p[3] for p in world.out.paths][-1] == "operator preferred a new path (iteration 1)"
    events = len(world.log.read("s1"))
    assert svc.answer("s1", 1, "b") == after and len(world.log.read("s1")) == events  # a retry
    with pytest.raises(Conflict, match="answered 'b' already"):
        svc.answer("s1", 1, "a")
    with pytest.raises(Conflict):
        svc.answer("s1", 5, "a")  # not the pending query
    with pytest.raises(NotFound):
        svc.answer("nope", 1, "a")


def test_the_same_session_id_with_other_parameters_is_a_conflict(world: World) -> None:
    svc = world.service()
    view = svc.create(req())
    assert svc.create(req()) == view  # a retried create
    with pytest.raises(Conflict, match="other parameters"):
        svc.create(req(budget=5))
    assert svc.create(req(session_id=None, robots={})).session_id == "gen-0"


def test_a_new_service_replays_every_session_exactly(world: World) -> None:
    svc = world.service()
    svc.create(req())
    svc.answer("s1", 1, "b")
    live = svc.status("s1", detail=True)
    again = world.service()
    assert again.replay() == 1
    replayed = again.status("s1", detail=True)
    assert replayed.model_copy(update={"estimate": live.estimate, "intervals": live.intervals}) == live
    assert replayed.estimate == pytest.approx(live.estimate, abs=1e-6)  # the interior-point LPs agree to 1e-6 s
    assert np.allclose(replayed.intervals or [], live.intervals or [], atol=1e-6)
    assert again.sessions()[0].iteration == 1


def test_a_session_whose_next_query_was_never_logged_gets_it_after_replay(world: World) -> None:
    svc = world.service()
    svc.create(req())
    svc.answer("s1", 1, "a")
    world.log.logs["s1"] = [e for e in world.log.logs["s1"] if e[0] != "query:2"]  # crashed before logging it
    again = world.service()
    again.replay()
    assert again.heal() == 1
    view = again.status("s1")
    assert view.pending is not None and view.pending.iteration == 2
    assert [k for k, _ in world.log.read("s1")][-1] == "query"


def test_a_log_that_cannot_be_folded_is_quarantined(world: World) -> None:
    svc = world.service()
    svc.create(req())
    world.log.append("bad", "answer:1", "answer", b"\x81\xa1v\x01")  # an answer without a created event
    again = world.service()
    assert again.replay() == 1 and list(again.quarantined) == ["bad"]
    assert "iteration" in again.quarantined["bad"]
    assert again.status("s1").pending is not None


def test_accept_writes_the_revision_and_sends_the_previewed_paths(world: World) -> None:
    world.specs.fleet = [AssignmentMsg(robot_id="r9", spec_id="fig", task=TaskMsg.of(TASK))]
    svc = world.service()
    svc.create(req())
    svc.answer("s1", 1, "b")
    preview = svc.preview("s1")
    assert [r.robot_id for r in preview.robots] == ["r9", "r1"]  # the fleet's robot, then the session's
    r9 = preview.robots[0]
    assert r9.before.travel_time == 8.0 and r9.after.travel_time < 8.0 and r9.changed
    with pytest.raises(Conflict, match="preview it again"):
        svc.accept("s1", "ann", iteration=0)  # the caller previewed an older state
    sent_before = len(world.out.paths)
    version = svc.accept("s1", "ann", iteration=1)
    w0 = [c.initial for c in world.planners["fig"].constraints().constraints]
    assert version.version == 2 and version.weights is not None
    assert version_weights(version, world.planners["fig"].constraints().constraints).tolist() == pytest.approx(
        preview.revision.weights
    )  # robots drive what was previewed; a weight the revision keeps at its written value is stored as not learned
    assert [w is None for w in version.weights] == [r == w for r, w in zip(preview.revision.weights, w0, strict=True)]
    sent = world.out.paths[sent_before:]
    assert [(p[0], p[1], p[2].travel_time) for p in sent] == [
        ("r9", 2, r9.after.travel_time),
        ("r1", 2, preview.robots[1].after.travel_time),
    ]
    assert world.out.notices[-1].what == "accepted" and world.out.notices[-1].version == 2
    with pytest.raises(Conflict, match="session s1 was accepted already: fig version 2"):
        svc.accept("s1", "ann")  # the session learned on version 1 and wrote version 2 (it said "moved on")
    assert len(world.out.paths) == sent_before + 2  # no robot got anything more


def test_the_revision_keeps_unasked_rules_as_written_and_says_why(world: World) -> None:
    svc = world.service()
    svc.create(req(policy="minSearch"))  # minSearch asks first about P1, which breaks both rules
    unasked = svc.revision("s1")
    assert {c.status for c in unasked.constraints} == {"kept hard"} and all(
        c.weight is None for c in unasked.constraints
    )
    assert all("never asked" in c.words for c in unasked.constraints)
    w0 = [c.initial for c in world.planners["fig"].constraints().constraints]
    assert unasked.weights == w0
    svc.answer("s1", 1, "b")  # the operator prefers P1, which breaks c1 and c2 to save 4 s
    learned = svc.revision("s1")
    assert [c.status for c in learned.constraints] == ["made soft", "made soft"]
    assert all(c.weight is not None and c.weight < 4.0 for c in learned.constraints)
    assert "robots now break it" in learned.constraints[0].words and learned.rules[0].status == "made soft"


def test_the_report_plans_before_and_after(world: World) -> None:
    svc = world.service()
    svc.create(req())
    svc.answer("s1", 1, "b")
    report = svc.report("s1")
    assert report.tasks[0].before.travel_time == 8.0 and report.time_ratio.before == pytest.approx(2.0)
    assert svc.report("s1") is report  # computed once per answer count


def test_detail_adds_intervals_that_narrow_with_answers(world: World) -> None:
    svc = world.service()
    svc.create(req())
    before = svc.status("s1", detail=True)
    svc.answer("s1", 1, "b")
    after = svc.status("s1", detail=True)
    assert before.intervals is not None and after.intervals is not None
    widths = lambda v: [hi - lo for lo, hi in v.intervals]  # noqa: E731
    assert sum(widths(after)) < sum(widths(before))


def test_an_answer_approving_a_new_path_is_asked_again_before_robots_get_it(world: World) -> None:
    svc = world.service()
    first = svc.create(req(publish="confirmed"))
    assert first.pending is not None
    sent = len(world.out.paths)
    held = svc.answer("s1", 1, "b")
    assert held.pending is not None and held.pending.confirms == 1 and "approves a new path" in (held.pending.why or "")
    assert held.pending.b == first.pending.b and held.best[0].travel_time == 8.0  # not approved yet
    assert len(world.out.paths) == sent  # no robot got the path
    confirmed = svc.answer("s1", 2, "b")
    assert confirmed.best[0].travel_time == first.pending.b.travel_time and len(world.out.paths) == sent + 1
    assert confirmed.pending is not None and confirmed.pending.confirms is None  # the strategy asks again


def test_a_confirmation_that_disagrees_is_settled_by_a_third_answer(
    world: World, monkeypatch: pytest.MonkeyPatch
) -> None:
    svc = world.service()
    svc.create(req(publish="confirmed", budget=6))
    svc.answer("s1", 1, "b")
    split = svc.answer("s1", 2, "a")
    assert split.pending is not None and split.pending.confirms == 1  # one vote each: asked a third time
    settled = svc.answer("s1", 3, "a")
    assert settled.overruled == [1] and settled.best[0].travel_time == 8.0
    assert any("outvoted" in n for n in settled.notes)
    calls = []
    real = views.disputed
    monkeypatch.setattr(views, "disputed", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert svc.status("s1").notes == settled.notes and calls == []  # a note's LPs run once, not per view
    assert settled.pending is not None
    later = svc.answer("s1", settled.pending.iteration, "a")
    assert later.notes == settled.notes and calls == []  # nor per later answer
    again = world.service()
    again.replay()
    assert again.status("s1").overruled == [1]  # the log replays the votes exactly


def test_on_accept_no_path_reaches_robots_during_the_session(world: World) -> None:
    svc = world.service()
    svc.create(req(publish="on accept"))
    sent = len(world.out.paths)
    svc.answer("s1", 1, "b")
    view = svc.answer("s1", 2, "b")
    assert view.best[0].travel_time < 8.0 and len(world.out.paths) == sent


def test_the_sessions_plan_each_task_and_weight_once(world: World) -> None:
    asked: list[tuple[str, bytes]] = []
    local = world.planners["fig"]
    inner = local.plan_batch

    def counting(tasks: Any, weights: np.ndarray) -> Any:
        asked.extend((t.task_id, w.tobytes()) for w in np.atleast_2d(weights) for t in tasks)
        return inner(tasks, weights)

    local.plan_batch = counting  # type: ignore[method-assign]
    service = world.service()
    view = service.create(req(budget=6))
    assert view.pending is not None and view.pending.b is not None
    first = view.pending.b
    while not view.done and view.pending is not None:
        view = service.answer("s1", view.pending.iteration, "b")
    queries = list(asked)
    assert queries and len(set(queries)) == len(queries)  # the strategy asks again; the memo answers
    before = len(asked)
    other = service.create(req(session_id="s2", budget=6, robots={}))  # s1 holds r1 until accepted or closed
    assert len(asked) == before  # s1 planned its initial path and first query already
    assert other.pending is not None and other.pending.b == first


def test_a_session_on_a_version_a_session_learned_starts_from_its_weights_and_keeps_them(world: World) -> None:
    """Session 1 makes c1 and c2 soft and is accepted: r1 drives P1 (4 s). Session 2 on that version
    starts from its weights, not from the rules as written: its first path is P1, r1 is not sent
    back to the 8 s detour, and a revision that touches nothing writes version 2's weights again."""
    svc = world.service()
    svc.create(req(budget=1, policy="minSearch"))
    svc.answer("s1", 1, "b")
    v2 = svc.accept("s1", "ann")
    assert v2.weights is not None and world.out.paths[-1][2].travel_time == 4.0  # r1 drives P1
    second = svc.create(req(session_id="s2", budget=1, policy="minSearch"))
    assert second.spec_version == 2 and second.best[0].travel_time == 4.0  # A: the path robots drive
    robot, version, path, reason = world.out.paths[-1]
    assert (robot, version, path.travel_time) == ("r1", 2, 4.0) and "version 2 learned" in reason
    untouched = svc.revision("s2")
    assert untouched.weights == pytest.approx(v2.weights)  # nothing answered: version 2's weights, not w0
    assert {c.status for c in untouched.constraints} <= {"kept", "kept hard"}
    soft = [c for c in untouched.constraints if c.status == "kept"]
    assert soft and all(c.words.startswith("never asked: kept as this version has it; robots") for c in soft)
    report = svc.report("s2")
    assert report.tasks[0].before.travel_time == 4.0  # "before" is what robots drove


def test_an_accept_stores_only_the_weights_it_changed(world: World) -> None:
    """The operator keeps P0 over P1: both rules stay at their written (hard) weights, and the
    accepted version stores them as not learned (None), so its diff (by ``diff_specs``, which lists
    a weight learned on one side only) names no weight; it stored every constraint's bound, and the
    diff listed all 184 constraints of the Nav2 depot as changed."""
    svc = world.service()
    svc.create(req(budget=1, policy="minSearch"))
    svc.answer("s1", 1, "a")
    v2 = svc.accept("s1", "ann")
    assert v2.weights == [None, None]
    svc.create(req(session_id="s2", budget=1, policy="minSearch"))
    svc.answer("s2", 1, "b")  # now they become soft: stored as learned
    v3 = svc.accept("s2", "ann")
    table = world.planners["fig"].constraints().constraints
    assert v3.weights is not None and all(w is not None and w < c.upper for w, c in zip(v3.weights, table, strict=True))


def counting_reads(world: World) -> list[str]:
    """The sessions whose logs are read from now on, in order."""
    read, asked = world.log.read, []

    def counted(session_id: str) -> list[tuple[str, bytes]]:
        asked.append(session_id)
        return read(session_id)

    world.log.read = counted  # type: ignore[method-assign]
    return asked


def test_a_settled_session_is_not_folded_at_start_and_is_folded_when_asked_for(world: World) -> None:
    """A year of sessions: every log was read and folded at start, and every folded session stayed
    in memory; now a session over for good is listed from the summary its log ends with."""
    svc = world.service()
    svc.create(req(session_id="s1", robots={}))
    svc.answer("s1", 1, "a")
    svc.accept("s1", "ann")
    svc.create(req(session_id="s2", robots={}))
    svc.close("s2", "bob", "fleet-manager", "enough")
    svc.create(req(session_id="s3"))  # open, and holding r1
    listed = svc.sessions()
    assert [k for k, _ in world.log.read("s1")][-1] == "settled"
    assert [k for k, _ in world.log.read("s3")][-1] != "settled"
    again = world.service()
    asked = counting_reads(world)
    assert again.replay() == 3
    assert asked == ["s3"]  # only the open session's log was read
    assert again.sessions() == listed and again.open_sessions == 1
    held = again.lifecycle.held()
    assert list(held) == ["r1"] and held["r1"].session_id == "s3"
    view = again.status("s1")  # folded now, from its log
    assert asked == ["s3", "s1"] and view.state == "accepted" and view.accepted is not None
    assert again.status("s1") == view and asked == ["s3", "s1"]  # folded once
    with pytest.raises(Conflict, match="accepted already"):
        again.accept("s1", "ann")
    assert again.sessions() == listed


def test_a_settled_session_id_is_still_taken(world: World) -> None:
    svc = world.service()
    svc.create(req(session_id="s1", robots={}))
    svc.close("s1", "bob", "fleet-manager")
    again = world.service()
    again.replay()
    with pytest.raises(Conflict, match="exists with other parameters"):
        again.create(req(session_id="s1", robots={}, budget=9))
    assert again.create(req(session_id="s1", robots={})).state == "closed"  # the same request: the session


def test_an_ended_session_of_an_older_log_is_settled_on_replay(world: World) -> None:
    """A data folder written before summaries: its first start folds and settles it, the next does not read it."""
    svc = world.service()
    svc.create(req(session_id="s1", robots={}))
    svc.close("s1", "bob", "fleet-manager")
    world.log.logs["s1"] = [e for e in world.log.logs["s1"] if e[1] != "settled"]
    first = world.service()
    asked = counting_reads(world)
    first.replay()
    assert asked == ["s1"] and [k for k, _ in world.log.read("s1")][-1] == "settled"
    asked.clear()
    world.service().replay()
    assert asked == []


def test_folded_settled_sessions_go_back_to_their_summaries(world: World, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(settled_module, "SETTLED_KEEP", 2)
    svc = world.service()
    for sid in ("s1", "s2", "s3"):
        svc.create(req(session_id=sid, robots={}))
        svc.close(sid, "bob", "fleet-manager")
    listed = svc.sessions()
    assert sorted(svc._sessions) == ["s2", "s3"]  # the least recent went back to its summary
    asked = counting_reads(world)
    assert svc.status("s1").state == "closed" and asked == ["s1"]
    assert sorted(svc._sessions) == ["s1", "s3"] and svc.sessions() == listed


def test_the_list_pages_by_session_id(world: World) -> None:
    svc = world.service()
    for sid in ("s3", "s1", "s2"):
        svc.create(req(session_id=sid, robots={}))
    svc.close("s2", "bob", "fleet-manager")
    ids = [s.session_id for s in svc.sessions()]
    assert ids == ["s1", "s2", "s3"]
    assert [s.session_id for s in svc.sessions(limit=2)] == ["s1", "s2"]
    assert [s.session_id for s in svc.sessions(after="s2", limit=2)] == ["s3"]
    assert [s.session_id for s in svc.sessions(after="s1x")] == ["s2", "s3"]  # after any id, listed or not
    assert svc.sessions(after="s3") == []
