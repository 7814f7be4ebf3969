from dataclasses import replace

from shapely.geometry import box

from shared.rules.diff import WeightDelta, carried_weights, diff_specs
from shared.rules.model import Rule, RuleKind, Spec

ZONE = Rule("zone", RuleKind.AVOID_ZONE, box(0, 0, 1, 1), name="Charging bay")
ROAD = Rule("road", RuleKind.ONE_WAY_ROAD, box(0, 2, 10, 4), direction=(1.0, 0.0), name="Main road")
SPEC = Spec((ZONE, ROAD))  # constraints: zone/enter, road/against, road/follow


def test_rules_added_removed_and_changed_by_id() -> None:
    moved = replace(ZONE, polygon=box(1, 0, 2, 1))
    new = Spec((moved, Rule("bay", RuleKind.AVOID_ZONE, box(5, 5, 6, 6))))
    d = diff_specs(SPEC, new)
    assert (d.added, d.removed, d.changed, d.weights) == (("bay",), ("road",), ("zone",), ())
    assert diff_specs(SPEC, SPEC).empty


def test_learned_weights_that_changed_are_named_by_constraint_with_old_and_new() -> None:
    d = diff_specs(SPEC, SPEC, None, [12.0, 400.0, -0.25])
    assert d.added == d.removed == d.changed == ()
    assert d.weights == (
        WeightDelta("zone/enter", "zone", "Charging bay", None, 12.0),
        WeightDelta("road/against", "road", "Main road", None, 400.0),
        WeightDelta("road/follow", "road", "Main road", None, -0.25),
    )
    again = diff_specs(SPEC, SPEC, [12.0, 400.0, -0.25], [12.0, 3.5, -0.25 + 1e-12])
    assert again.weights == (WeightDelta("road/against", "road", "Main road", 400.0, 3.5),)
    assert diff_specs(SPEC, SPEC, [1.0, 2.0, 3.0], [1.0, 2.0, 3.0]).empty


def test_weights_are_matched_by_label_when_a_rule_before_them_is_removed() -> None:
    only_road = Spec((ROAD,))
    d = diff_specs(SPEC, only_road, [12.0, 400.0, -0.25], [400.0, -0.25])
    assert d.removed == ("zone",)
    assert d.weights == (WeightDelta("zone/enter", "zone", "Charging bay", 12.0, None),)


def test_a_new_version_keeps_the_learned_weights_of_its_unchanged_rules_only() -> None:
    moved = replace(ZONE, polygon=box(1, 0, 2, 1))
    bay = Rule("bay", RuleKind.AVOID_ZONE, box(5, 5, 6, 6))
    new = Spec((bay, moved, ROAD))  # constraints: bay/enter, zone/enter, road/against, road/follow
    assert carried_weights(SPEC, new, [12.0, 400.0, -0.25]) == (None, None, 400.0, -0.25)
    assert carried_weights(SPEC, SPEC, [12.0, None, -0.25]) == (12.0, None, -0.25)  # not learned stays so
    assert carried_weights(SPEC, new, None) is None  # nothing learned: nothing to keep
    assert carried_weights(SPEC, Spec((moved,)), [12.0, 400.0, -0.25]) is None  # every learned rule changed


def test_a_renamed_rule_keeps_its_weights_and_a_moved_one_shows_as_not_learned() -> None:
    renamed, moved = replace(ZONE, name="Bay"), replace(ROAD, polygon=box(0, 2, 9, 4))
    assert carried_weights(SPEC, Spec((renamed, ROAD)), [12.0, 400.0, -0.25]) == (12.0, 400.0, -0.25)
    new = Spec((ZONE, moved))
    kept = carried_weights(SPEC, new, [12.0, 400.0, -0.25])
    d = diff_specs(SPEC, new, [12.0, 400.0, -0.25], kept)
    assert d.changed == ("road",)
    assert d.weights == (
        WeightDelta("road/against", "road", "Main road", 400.0, None),
        WeightDelta("road/follow", "road", "Main road", -0.25, None),
    )
