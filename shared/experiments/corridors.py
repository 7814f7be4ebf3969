"""Specifications designed along the tasks' corridors, as the thesis' users drew theirs.

The thesis' specifications were drawn by people who knew the tasks (5.3.1: "the robot is
required to navigate between all marked areas"; 6.3: users of the same interface drew the
chapter 6 specifications): roads along the routes robots take, speed limits and avoid zones
where those routes pass. Rules drawn at random over the map mostly miss a task's paths and
teach nothing. Here every rule is placed on or beside a task's *corridor*, its fastest path
with every rule ignored (weights 0):

* a point at arc length ``s ~ U(margin, L - margin)`` of the corridor (``L`` its length), the
  corridor of rule k being task ``k mod T``'s, so that every task gets its share;
* a rectangle aligned with the corridor's segment there, ``a ~ U(SIZES[kind])`` m along, that
  spans the passage across: from the path to the nearest obstacle on either side, at most
  :data:`SPAN` m each way. People draw a road or a zone across an aisle, wall to wall; a strip a
  robot can pass beside would cost nothing to obey, since a 4-connected roadmap has many paths of
  the fastest path's time;
* an avoid zone, a 0.5 m/s speed-limit zone or a one-way road (direction along or against the
  task's travel, 1/2 each), in the proportions of the study's median specification
  (Table 5.1: 13 roads, 5 avoid and 7 speed zones; :func:`study_mix`).

A rule is redrawn (up to :data:`ATTEMPTS` times) when it leaves some task with no path that
violates no penalty (Lemma 2 needs one) or when an avoid zone covers a task's start or goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from shared.errors import InvalidInput, PrefleetError
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.rules.constraints import constraints_of
from shared.rules.features import constraint_column, edge_source_xy, explicit_feature_matrix
from shared.rules.model import Rule, RuleKind, Spec

FloatArray = npt.NDArray[np.float64]
STUDY_MEDIANS = {RuleKind.ONE_WAY_ROAD: 13, RuleKind.AVOID_ZONE: 5, RuleKind.SPEED_LIMIT_ZONE: 7}  # Table 5.1
SIZES = {  # length along the corridor, metres
    RuleKind.AVOID_ZONE: (1.5, 4.0),
    RuleKind.SPEED_LIMIT_ZONE: (3.0, 8.0),
    RuleKind.ONE_WAY_ROAD: (6.0, 16.0),
}
SPAN = 3.0  # a rule reaches at most this far across from its corridor to either side (metres)
GAP = 1.0  # a site's own rule counts as on a corridor when at most this far beside it (metres)
MARGIN = 1.0  # no rule is centred this close to a task's start or goal (metres of arc length)
SLOW = 0.5  # m/s, the speed limit of a designed zone (the roadmaps drive 0.5 and 1 m/s)
ATTEMPTS = 20


@dataclass(frozen=True)
class Corridor:
    """A task's fastest path (every rule ignored) as a polyline in map metres."""

    task: Task
    line: LineString

    @property
    def length(self) -> float:
        return float(self.line.length)


def corridors(planner: InProcessPlanner, tasks: list[Task]) -> list[Corridor]:
    """The corridor of each task: the states of its path for weights 0 (time only)."""
    out = []
    for t in tasks:
        r = planner.plan(t, np.zeros(planner.dim))
        xy = planner.graph.state_xy(r.states)
        keep = np.concatenate([[True], np.any(np.abs(np.diff(xy, axis=0)) > 1e-9, axis=1)])
        xy = xy[keep]
        if xy.shape[0] < 2:
            xy = np.vstack([xy, xy + 1e-6])
        out.append(Corridor(t, LineString(xy)))
    return out


def study_mix(constraints: int, *, road_constraints: int) -> dict[RuleKind, int]:
    """Rules of each kind for ``constraints`` constraints in the study's median proportions 13 : 5 : 7.

    A road counts ``road_constraints`` constraints (2 with its reward, thesis 6.3 footnote; 1
    when only penalties are learned, chapter 4); avoid and speed zones one each. With
    ``k = constraints / (13 r + 12)``: ``round(13 k)`` roads, ``round(5 k)`` avoid zones, the rest
    speed zones.
    """
    if constraints < 1 or road_constraints not in (1, 2):
        raise InvalidInput("constraints", "at least 1, roads of 1 or 2 constraints", (constraints, road_constraints))
    k = constraints / (STUDY_MEDIANS[RuleKind.ONE_WAY_ROAD] * road_constraints + 12)
    roads = min(round(13 * k), constraints // road_constraints)
    avoid = min(round(5 * k), constraints - road_constraints * roads)
    speed = constraints - road_constraints * roads - avoid
    return {RuleKind.ONE_WAY_ROAD: roads, RuleKind.AVOID_ZONE: avoid, RuleKind.SPEED_LIMIT_ZONE: speed}


def rules_mix(rules: int) -> dict[RuleKind, int]:
    """``rules`` traffic rules in the proportions 13 : 5 : 7 (the study's median specification has 21)."""
    total = sum(STUDY_MEDIANS.values())
    roads = round(rules * 13 / total)
    avoid = round(rules * 5 / total)
    return {RuleKind.ONE_WAY_ROAD: roads, RuleKind.AVOID_ZONE: avoid, RuleKind.SPEED_LIMIT_ZONE: rules - roads - avoid}


def _segment_at(line: LineString, s: float) -> tuple[Point, tuple[float, float]]:
    """The point at arc length ``s`` and the unit direction of the segment it lies on."""
    xy = np.asarray(line.coords)
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    ends = np.cumsum(seg)
    i = int(min(np.searchsorted(ends, s), seg.size - 1))
    d = (xy[i + 1] - xy[i]) / max(seg[i], 1e-12)
    p = line.interpolate(s)
    return Point(p.x, p.y), (float(d[0]), float(d[1]))


def free_reach(grid: OccupancyGrid, p: Point, normal: tuple[float, float], limit: float = SPAN) -> float:
    """Metres from ``p`` along ``normal`` to the first blocked cell or the map's edge, at most ``limit``."""
    blocked = grid.blocked_mask()
    steps = np.arange(grid.resolution, limit + 1e-9, grid.resolution / 2)
    row, col = grid.world_to_cell(p.x + normal[0] * steps, p.y + normal[1] * steps)
    inside = (row >= 0) & (row < grid.rows) & (col >= 0) & (col < grid.cols)
    hit = ~inside
    hit[inside] = blocked[row[inside], col[inside]]
    first = np.nonzero(hit)[0]
    return float(steps[first[0]] - grid.resolution / 2) if first.size else float(limit)


def place(corridor: Corridor, kind: RuleKind, rng: np.random.Generator, rule_id: str, grid: OccupancyGrid) -> Rule:
    """One rule of ``kind`` across ``corridor`` (module docstring)."""
    a = float(rng.uniform(*SIZES[kind]))
    lo, hi = (MARGIN, corridor.length - MARGIN) if corridor.length > 2 * MARGIN else (0.0, corridor.length)
    p, (dx, dy) = _segment_at(corridor.line, float(rng.uniform(lo, hi)))
    left = max(free_reach(grid, p, (-dy, dx)), 0.5)
    right = max(free_reach(grid, p, (dy, -dx)), 0.5)
    rect = affinity.rotate(box(-a / 2, -right, a / 2, left), math.atan2(dy, dx), origin=(0.0, 0.0), use_radians=True)
    poly = affinity.translate(rect, p.x, p.y)
    if kind is RuleKind.ONE_WAY_ROAD:
        sign = 1.0 if rng.random() < 0.5 else -1.0
        return Rule(rule_id, kind, poly, (sign * dx, sign * dy), None, f"Road {rule_id}")
    if kind is RuleKind.SPEED_LIMIT_ZONE:
        return Rule(rule_id, kind, poly, None, SLOW, f"Slow zone {rule_id}")
    return Rule(rule_id, kind, poly, None, None, f"Avoid zone {rule_id}")


def touches(rule: Rule, corridor: Corridor, gap: float = GAP) -> bool:
    """Whether the rule covers the corridor or lies at most ``gap`` m beside it."""
    return bool(rule.polygon.distance(corridor.line) <= gap + 1e-9)


def _clipped(rule: Rule, bounds: tuple[float, float, float, float]) -> Rule | None:
    poly = rule.polygon.intersection(box(*bounds))
    if not isinstance(poly, Polygon) or poly.is_empty or poly.area < 0.25:
        return None
    return Rule(rule.rule_id, rule.kind, poly, rule.direction, rule.max_speed, rule.name)


def penalty_edges(planner: InProcessPlanner, rule: Rule, src_xy: FloatArray) -> npt.NDArray[np.int64]:
    """The edges on which some penalty constraint of ``rule`` bites (``src_xy``: :func:`edge_source_xy`)."""
    cons = [c for c in constraints_of(Spec((rule,))) if c.sign > 0]
    cols = [constraint_column(planner.graph, c, "count", src_xy)[0] for c in cons]
    return np.unique(np.concatenate(cols)) if cols else np.zeros(0, dtype=np.int64)


def _drivable(planner: InProcessPlanner, blocked: npt.NDArray[np.bool_], tasks: list[Task]) -> bool:
    """Whether every task keeps a path over no ``blocked`` edge (one penalty at infinity)."""
    g = planner.graph
    probe = InProcessPlanner(g, explicit_feature_matrix(blocked[:, None].astype(np.float64), [1], g.edge_duration))
    try:
        for t in tasks:
            probe.plan(t, np.array([np.inf]))
    except PrefleetError:
        return False
    return True


def design_spec(
    planner: InProcessPlanner,
    ways: list[Corridor],
    mix: dict[RuleKind, int],
    rng: np.random.Generator,
    *,
    grid: OccupancyGrid,
    name: str,
) -> Spec:
    """Rules of ``mix`` placed across ``ways`` on ``grid`` (module docstring); ``planner`` on its graph, any spec.

    The kinds are drawn in a random order; rule k goes to corridor ``k mod len(ways)``.
    """
    if not ways:
        raise InvalidInput("tasks", "at least one task with a corridor")
    kinds = [k for k, n in mix.items() for _ in range(n)]
    order = rng.permutation(len(kinds))
    tasks = [c.task for c in ways]
    ends = [Point(t.start.x, t.start.y) for t in tasks] + [Point(t.goal.x, t.goal.y) for t in tasks]
    rules: list[Rule] = []
    src_xy = edge_source_xy(planner.graph)
    blocked = np.zeros(planner.graph.n_edges, dtype=bool)
    for k, idx in enumerate(order):
        kind, way = kinds[int(idx)], ways[k % len(ways)]
        for _ in range(ATTEMPTS):
            rule = _clipped(place(way, kind, rng, f"{name}-{k + 1}", grid), grid.bounds)
            if rule is None:
                continue
            if kind is RuleKind.AVOID_ZONE and any(rule.polygon.buffer(0.3).covers(e) for e in ends):
                continue
            more = blocked.copy()
            more[penalty_edges(planner, rule, src_xy)] = True
            if _drivable(planner, more, tasks):
                rules.append(rule)
                blocked = more
                break
    return Spec(tuple(rules), name)


def nearest_constraints(
    planner: InProcessPlanner, way: Corridor, columns: npt.NDArray[np.int64], n: int, rng: np.random.Generator
) -> tuple[npt.NDArray[np.int64], float]:
    """The ``n`` of ``columns`` whose polygons lie nearest the corridor (ties at random), and their share touching it.

    For a site's own rules (the depot's Nav2 masks and route graph): the constraints a user
    would think of for this task.
    """
    cons = planner.features.constraints
    polys = [cons[int(i)].polygon for i in columns]
    dist = np.asarray(shapely.distance(np.array(polys, dtype=object), way.line), dtype=np.float64)
    order = np.lexsort((rng.random(columns.size), dist))[:n]
    chosen = np.sort(columns[order])
    return chosen, float(np.mean(dist[order] <= GAP + 1e-9))
