import pytest
from shapely.geometry import Point, box

from shared.rules.constraints import PENALTY, REWARD, ConstraintKind, constraints_of, split_two_way
from shared.rules.model import Rule, RuleKind, Spec


def test_each_rule_kind_yields_its_signed_constraints() -> None:
    road = box(0, 0, 10, 2)
    spec = Spec(
        (
            Rule("a", RuleKind.AVOID_ZONE, box(0, 0, 1, 1)),
            Rule("s", RuleKind.SPEED_LIMIT_ZONE, box(0, 0, 1, 1), max_speed=0.5),
            Rule("r", RuleKind.ONE_WAY_ROAD, road, direction=(1.0, 0.0)),
            Rule("t", RuleKind.TWO_WAY_ROAD, road, direction=(1.0, 0.0)),
        )
    )
    cons = constraints_of(spec)
    assert [c.index for c in cons] == list(range(8))
    assert [(c.rule_id, c.kind, c.sign) for c in cons] == [
        ("a", ConstraintKind.ENTER, PENALTY),
        ("s", ConstraintKind.SPEEDING, PENALTY),
        ("r", ConstraintKind.AGAINST, PENALTY),
        ("r", ConstraintKind.FOLLOW, REWARD),
        ("t", ConstraintKind.AGAINST, PENALTY),
        ("t", ConstraintKind.FOLLOW, REWARD),
        ("t", ConstraintKind.AGAINST, PENALTY),
        ("t", ConstraintKind.FOLLOW, REWARD),
    ]
    assert cons[6].direction == (-1.0, 0.0) and cons[7].label == "t/lane2/follow"


@pytest.mark.parametrize(
    ("direction", "along_point"), [((1.0, 0.0), (5, 0.5)), ((-1.0, 0.0), (5, 1.5)), ((0.0, 1.0), (7.5, 1.0))]
)
def test_two_way_lanes_keep_right(direction: tuple[float, float], along_point: tuple[float, float]) -> None:
    along, against = split_two_way(box(0, 0, 10, 2), direction)
    assert along.area == pytest.approx(against.area)
    assert along.area + against.area == pytest.approx(20.0)
    assert along.contains(Point(*along_point))
