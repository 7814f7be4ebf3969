"""From rules to signed constraints (thesis 5.2.1).

Each rule yields constraints ``gamma_i = (E_i, w_i)``: a set of edges and an unknown weight.

=================  ==========================================  ==========
rule               constraint(s)                               sign
=================  ==========================================  ==========
avoid zone         edges entering the zone                     penalty
speed-limit zone   edges inside faster than the limit          penalty
one-way road       edges against the direction (penalty),      penalty,
                   edges along the direction (reward)          reward
two-way road       the same for each of its two lanes          2 + 2
=================  ==========================================  ==========

Penalty weights are >= 0, reward weights <= 0; bounds are set with the feature matrix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from shapely import affinity
from shapely.geometry import Polygon, box

from shared.rules.model import Rule, RuleKind, Spec

PENALTY = 1
REWARD = -1


class ConstraintKind(StrEnum):
    ENTER = "enter"
    SPEEDING = "speeding"
    AGAINST = "against"
    FOLLOW = "follow"


@dataclass(frozen=True)
class Constraint:
    """One signed constraint of a rule.

    ``sign`` is +1 for a penalty (weight in [0, u]) and -1 for a reward (weight in [l, 0]).
    """

    index: int
    rule_id: str
    kind: ConstraintKind
    polygon: Polygon
    direction: tuple[float, float] | None = None
    max_speed: float | None = None
    lane: int = 0

    @property
    def sign(self) -> int:
        """+1 (:data:`PENALTY`) for enter, speeding and against; -1 (:data:`REWARD`) for follow (thesis 5.2.1)."""
        return REWARD if self.kind is ConstraintKind.FOLLOW else PENALTY

    @property
    def label(self) -> str:
        lane = f"/lane{self.lane}" if self.lane else ""
        return f"{self.rule_id}{lane}/{self.kind.value}"


def split_two_way(polygon: Polygon, direction: tuple[float, float]) -> tuple[Polygon, Polygon]:
    """Split a road polygon along its axis into (lane along ``direction``, lane against it).

    The axis runs through the polygon's centroid parallel to ``direction``; with traffic
    keeping right, the half on the right of ``direction`` carries traffic along it.
    """
    dx, dy = direction
    cx, cy = polygon.centroid.x, polygon.centroid.y
    minx, miny, maxx, maxy = polygon.bounds
    reach = 2.0 * max(maxx - minx, maxy - miny, 1.0)
    # Half-plane to the right of the direction (normal (dy, -dx)), as a big rotated box.
    right = box(0.0, -reach, reach, reach)  # x >= 0 in a frame whose +x is the right normal
    angle = math.degrees(math.atan2(-dx, dy))
    right = affinity.translate(affinity.rotate(right, angle, origin=(0.0, 0.0)), cx, cy)
    along = polygon.intersection(right)
    against = polygon.difference(right)
    return _largest(along), _largest(against)


def _largest(geom: object) -> Polygon:
    if isinstance(geom, Polygon):
        return geom
    parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)]
    return max(parts, key=lambda g: g.area) if parts else Polygon()


def _road(rule: Rule, polygon: Polygon, direction: tuple[float, float], lane: int, start: int) -> list[Constraint]:
    return [
        Constraint(start, rule.rule_id, ConstraintKind.AGAINST, polygon, direction, lane=lane),
        Constraint(start + 1, rule.rule_id, ConstraintKind.FOLLOW, polygon, direction, lane=lane),
    ]


def constraints_of(spec: Spec) -> tuple[Constraint, ...]:
    """All constraints of a specification, in rule order."""
    out: list[Constraint] = []
    for rule in spec.rules:
        i = len(out)
        if rule.kind is RuleKind.AVOID_ZONE:
            out.append(Constraint(i, rule.rule_id, ConstraintKind.ENTER, rule.polygon))
        elif rule.kind is RuleKind.SPEED_LIMIT_ZONE:
            out.append(Constraint(i, rule.rule_id, ConstraintKind.SPEEDING, rule.polygon, max_speed=rule.max_speed))
        elif rule.kind is RuleKind.ONE_WAY_ROAD:
            assert rule.direction is not None
            out.extend(_road(rule, rule.polygon, rule.direction, 0, i))
        else:
            assert rule.direction is not None
            along, against = split_two_way(rule.polygon, rule.direction)
            back = (-rule.direction[0], -rule.direction[1])
            out.extend(_road(rule, along, rule.direction, 1, i))
            out.extend(_road(rule, against, back, 2, i + 2))
    return tuple(out)
