"""An example of every bus request, reply and event type, built from real values.

A path planned on the thesis' Fig. 4.3 graph, the bundled lattice settings, a small grid:
:func:`examples` gives one message of each type, keyed by type (store, planner, learner,
revision and event contracts), for the round trips of ``test_ops.py``.
"""

from __future__ import annotations

import numpy as np

from shared.contracts import learner as ln
from shared.contracts import planner as pl
from shared.contracts import revision as rv
from shared.contracts import store as st
from shared.contracts.base import Contract
from shared.contracts.common import ConstraintInfo, GridMsg, LatticeSettings, LatticeStats, PlanResultMsg, TaskMsg
from shared.contracts.events import (
    RobotCurrent,
    RobotCurrentReply,
    RobotNotice,
    RobotPathMsg,
    RobotStatus,
    SessionNotice,
    SpecAnnouncement,
)
from shared.lattice.config import LatticeConfig
from shared.learning.registry import STRATEGIES
from shared.maps.grid import OccupancyGrid, PointOfInterest
from tests.thesis_example import TASK, example_planner

LAT = LatticeSettings.of(LatticeConfig())
H = "ab" * 32


def examples() -> dict[type[Contract], Contract]:
    r = example_planner().plan(TASK, np.array([0.5, 0.5]))
    result = PlanResultMsg.of(r)
    task = TaskMsg.of(TASK)
    grid = GridMsg.of(OccupancyGrid(np.zeros((3, 4), np.int8), 0.5, (1.0, -2.0), (PointOfInterest("dock", 1, 1),)))
    version = st.SpecVersionMsg(
        spec_id="wh",
        version=2,
        parent=1,
        map_hash=H,
        author="ann",
        message="m",
        created_at="2026-12-15T00:00:00.000+00:00",
        geojson={"type": "FeatureCollection", "features": []},
        weights=[1.5, -0.25],
        lattice=LAT,
    )
    info = ConstraintInfo(
        index=0,
        rule_id="c1",
        rule_name="C one",
        label="c1/enter",
        kind="enter",
        sign=1,
        lower=0.0,
        upper=8.0,
        initial=8.0,
        unit="s per violating edge",
    )
    path = ln.PathView(
        task_id="t",
        travel_time=4.0,
        cost=5.0,
        violations=["c1/enter"],
        follows=[],
        phi=[1.0, 1.0],
        times=[0.0, 1.0],
        poses=[[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.5]],
    )
    view = ln.SessionView(
        session_id="s1",
        spec_id="wh",
        spec_version=1,
        strategy="deterministic",
        params={"policy": "minSearch", "subset": 5, "eps": 0.001},
        tasks=[task],
        robots={"t": ["r1"]},
        iteration=1,
        budget=20,
        done=True,
        state="closed",
        ended_because="closed by ann: wrong tasks",
        closure=ln.Closure(by="ann", at="2025-01-02T03:04:05.006+00:00", reason="wrong tasks"),
        pending=ln.QueryView(iteration=2, task_index=0, task_id="t", a=path, b=path),
        estimate=[8.0, 0.0],
        intervals=[[0.0, 8.0], [0.0, 1.0]],
        conflicts=[1],
        posterior=ln.PosteriorView(mean=[1.0, 2.0], std=[0.1, 0.2]),
        observations=1,
        regions=[rv.RegionView(task_id="t", posterior=0.7, travel_time=4.0, weights=[1.0, 2.0])],
        constraints=[info],
        best=[path],
        corrections=[1],
        versions=[1, 2],
        proposals=[
            ln.ProposalView(
                proposal_id=1,
                iteration=1,
                rule={"type": "Feature"},
                weight=2.5,
                cells=4,
                status="open",
                spec_version=None,
            )
        ],
        cost_map=ln.CostMapView(
            origin=[0.0, 0.0], cell_m=1.0, shape=[1, 2], rc=[[0, 0], [0, 1]], w=[1.0, 3.0], motions=["fwd"], u=[1.0]
        ),
    )
    brief = rv.PathBrief(travel_time=4.0, violations=[], poses=[[0.0, 0.0]])
    record = ln.RobotRecord(
        robot_id="r1",
        spec_id="wh",
        spec_version=1,
        task_id="t",
        duration_s=4.0,
        reason="spec wh version 1",
        published_at=1.5,
        poses=[[0.0, 0.0]],
    )
    ref = pl.SpecRef(spec_id="wh", spec_version=1)
    style_version = st.StyleVersionMsg(
        robot_type="tugger",
        version=2,
        parent=1,
        author="ann",
        message="m",
        created_at="2026-12-15T00:00:00.000+00:00",
        name="careful",
        weights=[0.2, 0.9, 0.6],
        k=8,
        connections=40,
        t_error=1.25,
        demonstrations=2,
        style={"version": 1, "name": "careful"},
    )
    robot_path = RobotPathMsg(
        robot_id="r1", spec_id="wh", spec_version=1, task_id="t", times=r.arrival, poses=r.poses, reason="x"
    )
    stored = st.StoredRobotPath(path=robot_path, published_at=2.5, mark="wh@1:t:4.0")
    outcome = rv.ConstraintOutcome(
        index=0,
        label="c1/enter",
        rule_id="c1",
        rule_name="C one",
        kind="enter",
        sign=1,
        unit="s per s of violation",
        status="made soft",
        weight=3.5,
        interval=[0.0, 3.9],
        posterior_std=None,
        asked=True,
        words="learned: the site accepts up to 3.5 s of detour to avoid one second in this zone",
    )
    revision = rv.Revision(
        session_id="s1",
        spec_id="wh",
        spec_version=1,
        iteration=2,
        strategy="deterministic",
        ended_because=None,
        conflicts=[],
        weights=[3.5, 0.0],
        constraints=[outcome],
        rules=[rv.RuleOutcome(rule_id="c1", rule_name="C one", status="made soft", words="w", constraints=[0])],
    )
    out: list[Contract] = [
        st.MapPut(map=grid, lattice=LAT),
        st.MapPutReply(map_hash=H, created=True, lattice=LAT, name="hall", pois=grid.pois),
        st.MapGet(map_hash=H),
        st.MapGetReply(map=grid, lattice=LAT),
        st.MapPoisPut(map_hash=H, pois=grid.pois),
        st.MapPoisReply(map_hash=H, pois=grid.pois),
        version,
        st.SpecCreate(spec_id="wh", map_hash=H, geojson=version.geojson, author="ann", message="m", lattice=LAT),
        st.SpecUpdate(spec_id="wh", base_version=1, geojson=version.geojson, author="a", message="m", weights=[1.0]),
        st.SpecGet(spec_id="wh", version=2),
        st.SpecList(spec_id="wh"),
        st.SpecListReply(versions=[version]),
        st.SpecDiff(spec_id="wh", a=1, b=2),
        st.SpecDiffReply(
            added=["x"],
            removed=[],
            changed=["y"],
            weights=[st.WeightChange(constraint="y/enter", rule_id="y", rule_name="Y", old=None, new=2.5)],
        ),
        st.SpecRevert(spec_id="wh", to_version=1, author="ann", message=None),
        st.LogAppend(session_id="s1", idem_key="answer:1", kind="answer", body=b"\x81\xa1v\x01"),
        st.LogAppendReply(seq=3, created=False),
        st.LogRead(session_id="s1", from_seq=2),
        st.LogReadReply(events=[st.LoggedEvent(seq=1, kind="created", body=b"x", idem_key="created", created_at="t")]),
        st.LogSessions(),
        st.LogSessionsReply(sessions=[st.LoggedSession(session_id="s1", last_kind="query", events=4)]),
        st.FleetPut(
            name="default", doc=st.FleetDoc(assignments=[st.AssignmentMsg(robot_id="r1", spec_id="wh", task=task)])
        ),
        st.FleetGet(name="default"),
        st.FleetGetReply(doc=st.FleetDoc()),
        st.StylePut(robot_type="tugger", style={"version": 1}, author="ann", message="m", base_version=2),
        st.StyleGet(robot_type="tugger", version=3),
        st.StyleList(robot_type=None),
        style_version,
        st.StyleListReply(styles=[style_version.model_copy(update={"style": None})]),
        st.Ok(),
        pl.PlanBatch(spec=ref, tasks=[task], weights=np.array([[0.5, 0.5], [1.0, np.inf]])),
        pl.StyleLearn(
            name="careful",
            map_hash=H,
            demonstrations=[np.array([[0.0, 0.5, 0.5, 0.0, 1.0], [1.0, 1.5, 0.5, 0.0, 1.0]])],
            neighbourhood={"step_m": 1.0},
            family={"tangents": [0.4]},
        ),
        pl.StyleLearnReply(style={"version": 1, "name": "careful"}),
        pl.PlanBatch(
            spec=pl.SpecRef(
                spec_id="wh", spec_version=1, style=pl.StyleRef(robot_type="tugger", version=2, control_set="full")
            ),
            tasks=[task],
            weights=np.array([[0.5, 0.5]]),
        ),
        pl.PlanBatchReply(results=[[result], [result]]),
        pl.ConstraintsGet(spec=ref),
        pl.ConstraintsReply(
            map_hash=H,
            lattice=LAT,
            constraints=[info],
            stats=LatticeStats(states=14, edges=30, nbytes=999, build_s=0.1),
        ),
        pl.Evaluate(spec=ref, paths=[pl.PathEdges(task_id="t", edges=r.edges)], weights=np.array([1.0, 2.0])),
        pl.EvaluateReply(paths=[pl.EvaluatedPath(task_id="t", travel_time=4.0, phi=r.phi, cost=None)]),
        pl.Entropy(spec=ref, weights=np.array([[0.0, 0.0]])),
        pl.EntropyReply(ratios=[1.0, 1.25]),
        pl.Snap(spec=ref, task=task, weights=np.array([1.0, 2.0]), via=np.array([[1.0, 0.5]])),
        pl.SnapReply(result=result),
        pl.CostMapGet(spec=pl.SpecRef(spec_id="wh", spec_version=1, cells_m=0.5)),
        pl.CostMapMsg(origin=[0.0, -1.0], cell_m=0.5, shape=[2, 3], rc=np.array([[0, 1], [1, 2]]), motions=["fwd"]),
        ln.SessionCorrect(session_id="s1", iteration=2, correction=ln.CorrectionMsg(drawn=np.ones((2, 2)), of="b")),
        ln.CorrectionPreview(session_id="s1", iteration=2, task_id="t", path=path, edges=[0, 3], explained=False),
        ln.SessionModify(session_id="s1", spec_version=3, author="ann"),
        ln.ProposalDecide(session_id="s1", proposal_id=1, decision="edit", rule={"type": "Feature"}, author="ann"),
        ln.SessionCreate(spec_id="wh", tasks=[task], strategy="merr", p_hat=0.9, robots={"t": ["r1"]}),
        view,
        ln.SessionStatus(session_id="s1", detail=True),
        ln.SessionAnswer(session_id="s1", iteration=2, choice="same"),
        ln.SessionAccept(session_id="s1", author="ann", iteration=2),
        ln.SessionClose(session_id="s1", author="ann", role="fleet-manager", reason="wrong tasks"),
        ln.SessionAcceptReply(version=version),
        ln.SessionRef(session_id="s1"),
        rv.SessionReport(
            session_id="s1",
            iteration=3,
            time_ratio=rv.BeforeAfter(before=1.5, after=1.1),
            entropy_ratio=rv.BeforeAfter(before=1.2, after=1.0),
            tasks=[rv.TaskReport(task_id="t", before=brief, after=brief, changed=False)],
            tasks_converged=1,
        ),
        revision,
        rv.SessionPreview(session_id="s1"),
        rv.AcceptPreview(
            revision=revision,
            robots=[rv.RobotPreview(robot_id="r1", task_id="t", before=brief, after=brief, changed=False)],
        ),
        ln.SessionList(),
        ln.SessionListReply(
            sessions=[
                ln.SessionSummary(
                    session_id="s1",
                    spec_id="wh",
                    spec_version=1,
                    strategy="merr",
                    iteration=0,
                    budget=5,
                    done=True,
                    state="accepted",
                    accepted_version=2,
                    tasks=1,
                )
            ]
        ),
        ln.StrategyList(),
        ln.StrategyListReply(strategies=list(STRATEGIES)),
        ln.RobotsRefresh(spec_id="wh"),
        ln.RobotsRefreshReply(robots=2, sent=["r1"], stopped=["r2"]),
        ln.RobotPaths(),
        ln.RobotPathsReply(robots=[record]),
        SpecAnnouncement(spec_id="wh", version=2, map_hash=H, author="ann"),
        robot_path,
        st.RobotPathsPut(paths=[stored]),
        st.RobotPathsGet(),
        st.RobotPathsGetReply(paths=[stored]),
        ln.RobotsAssign(doc=st.FleetDoc(assignments=[st.AssignmentMsg(robot_id="r1", spec_id="wh", task=task)])),
        RobotCurrent(),
        RobotCurrentReply(path=robot_path),
        SessionNotice(session_id="s1", what="answered", iteration=1, done=False, pending=2, view=view),
        RobotNotice(robot=record),
        RobotStatus(
            robot_id="robot-1",
            state="driving",
            seq=3,
            spec_id="wh",
            spec_version=2,
            x=1.5,
            y=-2.0,
            heading=0.5,
            speed=0.8,
            progress=0.25,
            elapsed_s=4.0,
            stamp=1.8e9,
        ),
    ]
    return {type(m): m for m in out}
