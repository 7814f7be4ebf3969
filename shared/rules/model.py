"""Traffic rules as a fleet manager draws them (thesis 5.1, 5.2.1).

* ``avoid_zone`` — a polygon the robot should not enter;
* ``speed_limit_zone`` — a polygon with a maximum speed in m/s;
* ``one_way_road`` — a polygon with a direction of travel;
* ``two_way_road`` — a polygon with a direction; it carries two opposed lanes, traffic
  keeping right: the half to the right of ``direction`` runs along it, the other half against.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from shapely.geometry import Polygon

from shared.errors import NotFound


class RuleKind(StrEnum):
    AVOID_ZONE = "avoid_zone"
    SPEED_LIMIT_ZONE = "speed_limit_zone"
    ONE_WAY_ROAD = "one_way_road"
    TWO_WAY_ROAD = "two_way_road"


@dataclass(frozen=True)
class Rule:
    """One traffic rule.

    Attributes
    ----------
    rule_id:
        Stable identifier, unique within a specification.
    kind:
        What the rule asks for.
    polygon:
        The area it covers, map-frame metres (shapely polygons are immutable).
    direction:
        Unit vector (dx, dy) of the direction of travel, for roads.
    max_speed:
        Speed limit in m/s, for speed-limit zones.
    name:
        Human-readable label.
    """

    rule_id: str
    kind: RuleKind
    polygon: Polygon
    direction: tuple[float, float] | None = None
    max_speed: float | None = None
    name: str = ""


@dataclass(frozen=True)
class Spec:
    """A specification: an ordered set of traffic rules for one map."""

    rules: tuple[Rule, ...]
    name: str = "spec"

    def rule(self, rule_id: str) -> Rule:
        for r in self.rules:
            if r.rule_id == rule_id:
                return r
        raise NotFound("rule", rule_id)
