"""The DrivingStyle value (learned end to end, serialised, validated) and rule learning on its lattice."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from shapely.geometry import box

from shared.control_sets.demonstrations import Demonstration
from shared.control_sets.learning import learn_style
from shared.control_sets.style import STYLE_VERSION, DrivingStyle
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import Cancelled, InvalidInput, PlanningError
from shared.learning import session as ls
from shared.learning.deterministic import Deterministic
from shared.learning.operators import DeterministicOperator
from shared.planning import InProcessPlanner, Pose
from shared.rules.features import feature_matrix
from shared.rules.model import Rule, RuleKind, Spec
from tests.style_example import DRIVES, FLOOR, learn_small

GRID, TASKS = FLOOR, DRIVES


@pytest.fixture(scope="module")
def learned(small_library: TrajectoryLibrary) -> tuple[DrivingStyle, Any, Any]:
    return learn_small(small_library)


def test_a_style_round_trips_through_json(learned: tuple[DrivingStyle, Any, Any]) -> None:
    style, est, sol = learned
    text = json.dumps(style.to_dict())
    back = DrivingStyle.from_dict(json.loads(text))
    assert back.to_dict() == style.to_dict()
    assert back.content_hash() == style.content_hash()
    assert back.weights == pytest.approx(tuple(est.weights))
    assert len(back.connections) == sol.size and back.t_error == pytest.approx(sol.t_error)
    assert back.solver["method"] in ("milp", "greedy", "cover") and back.estimate["samples"] == 8


def test_the_stored_control_set_is_the_learned_one(
    learned: tuple[DrivingStyle, Any, Any], small_library: TrajectoryLibrary
) -> None:
    style, est, sol = learned
    chosen, member = style.control_set(small_library)
    assert np.array_equal(chosen, sol.chosen)
    expected, _ = small_library.optimal_members(est.weights)
    assert np.array_equal(member[chosen], expected[chosen])


def _bad(style: DrivingStyle, **changes: Any) -> dict[str, Any]:
    return {**style.to_dict(), **changes}


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"version": 2}, "style.version"),
        ({"weights": [1.0, -1.0, 0.0]}, "style.weights"),
        ({"k": 0}, "style.k"),
        ({"connections": [[0, 0, 9, 0, 0, 0, 0]]}, "style.connections[0]"),
        ({"connections": [[0, 0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0, 1]]}, "style.connections[1]"),
        ({"connections": [[0, 0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0, 0]], "k": 1}, "style.connections"),
        ({"t_error": 0.5}, "style.t_error"),
        ({"colour": "red"}, "style.colour"),
        ({"neighbourhood": {"step_m": 1.0}}, "style.neighbourhood.speeds_mps"),
    ],
)
def test_a_bad_style_names_the_field(learned: tuple[DrivingStyle, Any, Any], change: dict, field: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(InvalidInput) as err:
        DrivingStyle.from_dict(_bad(learned[0], **change))
    assert err.value.field == field


def test_a_member_the_library_finds_infeasible_is_refused(
    learned: tuple[DrivingStyle, Any, Any], small_library: TrajectoryLibrary
) -> None:
    style = learned[0]
    p, v, dx, dy, h, v2, _ = style.connections[0]
    nb = small_library.neighbourhood
    b = (p * nb.n_speeds + v) * nb.n_box_states + int(nb.box_state(nb.box_position(dx, dy), h, v2))
    infeasible = np.nonzero(~small_library.feasible[b])[0]
    assert infeasible.size > 0
    rows = [[p, v, dx, dy, h, v2, int(infeasible[0])], *map(list, style.connections[1:])]
    bad = DrivingStyle.from_dict(_bad(style, connections=rows))
    with pytest.raises(InvalidInput, match=r"style.connections\[0\]"):
        bad.control_set(small_library)


def test_rule_weights_are_learned_unchanged_on_a_learned_lattice(learned: tuple[DrivingStyle, Any, Any]) -> None:
    """An avoid zone and a one-way road on the style's lattice: the deterministic learner (Alg. 3) with a
    simulated operator ends on the operator's optimal path, as on any lattice."""
    style = learned[0]
    lat = style.lattice(GRID)
    spec = Spec(
        (
            Rule("zone", RuleKind.AVOID_ZONE, box(3.0, 3.0, 5.0, 5.5)),
            Rule("lane", RuleKind.ONE_WAY_ROAD, box(0.0, 0.0, 8.0, 2.0), direction=(1.0, 0.0)),
        )
    )
    features = feature_matrix(lat.graph, spec)
    assert features.phi.nnz > 0 and features.dim == 3  # the road: against (penalty) and along (reward)
    planner = InProcessPlanner(lat.graph, features)
    w_user = np.array([4.0, 3.0, 0.0]) * np.where(features.signs > 0, 1.0, 0.0)
    cfg = ls.SessionConfig("s", "spec", 1, "h", TASKS, {}, "deterministic", 30, 0, features.lower, features.upper, 1e-3)
    w0 = features.initial_weights()
    state = ls.start(cfg, tuple(ls.Candidate(w0, r) for r in planner.plan_batch(list(TASKS), w0[None, :])[0]))
    strategy, operator = Deterministic("minSearch"), DeterministicOperator(w_user)
    while not state.done and (q := strategy.propose(state, planner)) is not None:
        state = ls.answer(ls.pose_query(state, q), q.iteration, operator.answer(q))
    assert state.answers >= 1
    for task, best in zip(TASKS, state.best, strict=True):
        optimum = planner.plan(task, w_user)
        assert best.result.travel_time + best.result.phi @ w_user == pytest.approx(optimum.cost, rel=1e-9)


def test_a_demonstration_the_map_cannot_hold_is_named_by_its_index(small_library: TrajectoryLibrary) -> None:
    inside = Demonstration(Pose(0.5, 0.5, 0, 1), Pose(6.5, 7.5), np.array([1.0, 1.0, 1.0]))
    off = Demonstration(Pose(40.5, 0.5, 0, 1), Pose(6.5, 7.5), np.array([1.0, 1.0, 1.0]))  # FLOOR is 8 m wide
    with pytest.raises(PlanningError) as err:
        learn_style("x", FLOOR, [inside, off], library=small_library, k=8, rng=np.random.default_rng(0), samples=1)
    assert err.value.field == "demonstrations[1].start"
    assert err.value.message.startswith("demonstrations[1]: start (40.50, 0.50) m")  # not "task demo-1"


def test_learning_stops_once_its_caller_is_gone(small_library: TrajectoryLibrary) -> None:
    drive = Demonstration(Pose(0.5, 0.5, 0, 1), Pose(6.5, 7.5), np.array([1.0, 1.0, 1.0]))
    asked: list[int] = []

    def gone() -> str | None:  # the caller leaves after the worker has planned a few drives
        asked.append(1)
        return "its caller is gone" if len(asked) > 5 else None

    with pytest.raises(Cancelled, match="learning style x was cancelled: its caller is gone"):
        learn_style(
            "x", FLOOR, [drive] * 3, library=small_library, k=8, rng=np.random.default_rng(0), samples=1000, gone=gone
        )
    assert len(asked) == 6  # not one more lattice nor drive once it had answered


def test_a_style_of_a_newer_format_with_new_fields_is_refused_naming_its_version(
    learned: tuple[DrivingStyle, Any, Any],
) -> None:
    newer = _bad(learned[0], version=STYLE_VERSION + 1, turn_penalty=0.3)  # a field this prefleet lacks
    with pytest.raises(InvalidInput) as err:
        DrivingStyle.from_dict(newer)
    assert err.value.field == "style.version"  # before: style.turn_penalty, "no such field"
    assert f"1 to {STYLE_VERSION}" in err.value.message and "newer prefleet" in err.value.message


@pytest.mark.parametrize("bad", [0, -1, True, "1", None])
def test_a_style_version_that_is_no_format_version_is_refused(learned: tuple[DrivingStyle, Any, Any], bad: Any) -> None:
    with pytest.raises(InvalidInput) as err:
        DrivingStyle.from_dict(_bad(learned[0], version=bad))
    assert err.value.field == "style.version" and "newer" not in err.value.message


def test_a_style_without_a_version_is_read_as_todays(learned: tuple[DrivingStyle, Any, Any]) -> None:
    old = learned[0].to_dict()
    del old["version"]
    back = DrivingStyle.from_dict(old)
    assert back.to_dict() == learned[0].to_dict() and back.to_dict()["version"] == STYLE_VERSION
