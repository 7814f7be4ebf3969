"""The corrections strategy in a session (thesis Algorithm 7), in memory, on the floor lattice.

The specification has no rules. The operator's hidden cost map charges 10 s per metre inside
the block (1 elsewhere, the prior); shown a path, it answers "fine" when the path is optimal
for it and otherwise sends its optimum as the correction. The session ends when every task's
optimal path under the learned weights was approved, and its accepted specification keeps the
robots out of the block.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from shared.contracts.learner import CorrectionMsg
from shared.errors import InvalidInput
from shared.learning.corrections.features import planner_weights
from shared.planning import Pose, Task
from shared.rules.geojson import spec_from_geojson
from tests.shared.learning.floor import ACROSS, BLOCK, CORNER
from tests.shared.sessions.floor_world import LATTICE, FloorWorld, create

BACK = Task("back", Pose(7.25, 1.75, heading=4), Pose(0.75, 2.25))
CELL = 0.5


def test_a_corrections_session_learns_the_hidden_cost_map_and_its_result_steers_the_robots() -> None:
    w = FloorWorld()
    w.specs.add("open", [])
    svc = w.service()
    view = create(svc, "open", [ACROSS, BACK], "corrections", budget=20, seed=4, cell_m=CELL)
    sid = view.session_id
    assert view.params == {"budget": 20, "seed": 4, "publish": "confirmed", "cell_m": CELL, "lam": 0.5}
    assert view.constraints == [] and view.estimate == [] and view.cost_map is not None
    cells = w.planners.planner("open", 1, cells_m=CELL)
    cf = cells.cells
    assert cf is not None
    w_star = np.where(shapely.contains_xy(BLOCK, *cf.cost_map.centres().T), 10.0, 1.0)
    v_star = planner_weights(w_star, np.ones(cf.n_motions))
    tasks = {t.task_id: t for t in (ACROSS, BACK)}
    optimum = {k: cells.plan_batch([t], v_star[None, :])[0][0] for k, t in tasks.items()}

    def hidden_cost(edges: list[int] | np.ndarray) -> float:
        return float(cells.planner.path_result("x", np.asarray(edges, dtype=np.int64), v_star).cost)

    corrections = fines = 0
    while view.pending is not None:
        q = view.pending
        assert q.kind == "single" and q.b is None
        shown = svc._runtime(sid).state.pending
        assert shown is not None
        if hidden_cost(shown.a.result.edges) > hidden_cost(optimum[q.task_id].edges) + 1e-6:
            view = svc.feedback.correct(sid, q.iteration, CorrectionMsg(edges=optimum[q.task_id].edges))
            corrections += 1
        else:
            view = svc.answer(sid, q.iteration, "fine")
            fines += 1
    assert view.ended_because is not None and "no new path" in view.ended_because  # Z is empty: every task approved
    assert corrections >= 1 and fines >= 2 and view.iteration == corrections + fines < 20
    # training error 0 (eq. 9.6): the learned weights' optimum is the operator's, for every task
    learned = np.asarray(svc._runtime(sid).strategy.final_weights(svc._runtime(sid).state))
    for k, t in tasks.items():
        mine = cells.plan_batch([t], learned[None, :])[0][0]
        assert hidden_cost(mine.edges) == pytest.approx(hidden_cost(optimum[k].edges))
    assert view.cost_map is not None and max(view.cost_map.w) > 1.0 + 1e-3
    report = svc.report(sid)
    assert report.tasks_converged == 2 and any(r.changed for r in report.tasks)

    # a restarted service folds the same learning state from the log
    again = w.service()
    again.replay()
    np.testing.assert_allclose(
        again._runtime(sid).strategy.final_weights(again._runtime(sid).state), learned, atol=1e-6
    )

    # accepted: the learned penalty areas as avoid zones, measured in metres; robots keep out of the block
    v2 = svc.accept(sid, "fm")
    assert v2.version == 2 and v2.lattice.features == "length" and v2.weights is not None
    zones = spec_from_geojson(v2.geojson).rules
    assert zones and len(v2.weights) == len(zones) and all(x > 0 for x in v2.weights)
    assert any(z.polygon.intersects(BLOCK) for z in zones)
    planner = w.planners.planner("open", 2)
    paths = planner.plan_batch([ACROSS, BACK], np.array(v2.weights)[None, :])[0]
    before = w.planners.planner("open", 1).plan_batch([ACROSS, BACK], np.zeros((1, 0)))[0]
    for p, b in zip(paths, before, strict=True):
        assert shapely.intersects_xy(BLOCK, *b.poses[:, :2].T).any()  # the fastest path crosses the block
        assert not shapely.intersects_xy(BLOCK, *p.poses[:, :2].T).any()


def test_the_corrections_strategy_shows_one_path_and_takes_only_corrections_or_fine() -> None:
    w = FloorWorld()
    w.specs.add("open", [])
    w.specs.add("ruled", [CORNER])
    svc = w.service()
    with pytest.raises(InvalidInput, match="spec_id"):  # rules measured per edge cannot take a cost map's s/m
        create(svc, "ruled", [ACROSS], "corrections", cell_m=CELL)
    with pytest.raises(InvalidInput, match="cell_m"):
        create(svc, "open", [ACROSS], "deterministic", cell_m=CELL)  # not a parameter of that strategy
    view = create(svc, "open", [ACROSS], "corrections", budget=5, cell_m=CELL)
    with pytest.raises(InvalidInput, match="choice"):
        svc.answer(view.session_id, 1, "a")
    with pytest.raises(InvalidInput, match="of"):
        svc.feedback.correct(view.session_id, 1, CorrectionMsg(drawn=np.array([[3.0, 0.5], [5.0, 0.5]]), of="b"))
    drawn = svc.feedback.preview(view.session_id, 1, CorrectionMsg(drawn=np.array([[3.0, 0.5], [5.0, 0.5]])))
    xy = np.array(drawn.path.poses)[:, :2]
    assert drawn.explained and xy[:, 1].min() <= 0.75  # the drawn detour below the block is in the path
    assert drawn.path.violations == []  # no rules to break


def test_a_corrections_session_continues_under_a_version_with_rules_in_metres_only() -> None:
    w = FloorWorld()
    w.specs.add("open", [])
    w.specs.add("open", [CORNER], lattice=LATTICE.model_copy(update={"features": "length"}))
    w.specs.add("open", [CORNER])  # measured per edge
    svc = w.service()
    view = create(svc, "open", [ACROSS], "corrections", budget=5, cell_m=CELL, spec_version=1)
    sid = view.session_id
    view = svc.answer(sid, 1, "fine")
    learned = svc._runtime(sid).strategy.final_weights(svc._runtime(sid).state)
    with pytest.raises(InvalidInput, match="spec_version: expected for the corrections strategy"):
        svc.feedback.modify(sid, 3, "ann")
    view = svc.feedback.modify(sid, 2, "ann")
    assert view.versions == [1, 2] and view.iteration == 1 and [c.rule_id for c in view.constraints] == ["corner"]
    again = svc._runtime(sid)
    np.testing.assert_allclose(again.strategy.final_weights(again.state), learned)  # the cost map is the same
    assert view.pending is None or view.pending.kind == "single"
