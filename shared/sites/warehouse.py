"""Seeded procedural warehouse: racks and aisles, loading docks, a charging area, an assembly
line that must not be crossed, and pedestrian areas, with a sample traffic specification.

::

    y ^  north road (one-way west)                      break area
      |  chg  | aisle 6  <-- | rack | ... |  walkway  | line |  st3
      |  chg  | aisle 5  --> | rack |     |  (slow)   | |  | st2
      |       |  ...     cross aisles (one-way N / S)  | gap  st1
      |  main road (two-way, four constraints)                   office
      |  dock apron (slow)  dock1  dock2  dock3  dock4  dock5
      +--------------------------------------------------------------> x

The same seed always gives the same site; sizes and positions vary with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon, box

from shared.errors import InvalidInput
from shared.maps.grid import OCCUPIED, OccupancyGrid, PointOfInterest
from shared.rules.model import Rule, RuleKind, Spec
from shared.sites.site import Site, random_task_pairs, tasks_between

EAST, WEST, NORTH, SOUTH = (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)


@dataclass(frozen=True)
class WarehouseConfig:
    width_m: float = 44.0
    height_m: float = 30.0
    resolution: float = 0.1
    seed: int = 7
    n_tasks: int = 12

    def __post_init__(self) -> None:
        if not (30.0 <= self.width_m <= 400.0 and 22.0 <= self.height_m <= 400.0):
            raise InvalidInput("size", "width 30..400 m and height 22..400 m", (self.width_m, self.height_m))
        if not 0.02 <= self.resolution <= 0.5:
            raise InvalidInput("resolution", "0.02..0.5 m per cell", self.resolution)


class _Painter:
    def __init__(self, cfg: WarehouseConfig) -> None:
        self.r = cfg.resolution
        self.cells = np.zeros((round(cfg.height_m / self.r), round(cfg.width_m / self.r)), dtype=np.int8)

    def fill(self, x0: float, y0: float, x1: float, y1: float, value: int = OCCUPIED) -> None:
        c0, c1 = round(x0 / self.r), round(x1 / self.r)
        r0, r1 = round(y0 / self.r), round(y1 / self.r)
        self.cells[max(r0, 0) : r1, max(c0, 0) : c1] = value


def _rule(
    rid: str,
    kind: RuleKind,
    poly: Polygon,
    name: str,
    *,
    direction: tuple[float, float] | None = None,
    max_speed: float | None = None,
) -> Rule:
    return Rule(rid, kind, poly, direction, max_speed, name)


def generate_warehouse(cfg: WarehouseConfig | None = None) -> Site:
    """Generate the site for ``cfg`` (deterministic in ``cfg.seed``)."""
    cfg = cfg or WarehouseConfig()
    rng = np.random.default_rng(cfg.seed)
    W, H = cfg.width_m, cfg.height_m
    p = _Painter(cfg)
    wall = 0.2
    p.fill(0, 0, W, wall)
    p.fill(0, H - wall, W, H)
    p.fill(0, 0, wall, H)
    p.fill(W - wall, 0, W, H)

    rules: list[Rule] = []
    pois: list[PointOfInterest] = []
    rack_x0, rack_x1 = 6.0, W - 13.0
    field_y0, field_y1 = 6.5, H - 4.5
    line_x = W - 8.5
    # Office block in the south-east corner.
    p.fill(W - 7.0, 0, W, 2.6)

    # Loading docks along the south wall with their slow apron.
    n_docks = 5
    dock_xs = np.linspace(8.0, W - 12.0, n_docks) + rng.uniform(-0.8, 0.8, n_docks)
    for k, x in enumerate(dock_xs, start=1):
        pois.append(PointOfInterest(f"dock-{k}", round(float(x), 2), 1.5, "dock"))
    rules.append(
        _rule("dock-apron", RuleKind.SPEED_LIMIT_ZONE, box(wall, wall, W - 7.0, 2.9), "Dock apron", max_speed=0.5)
    )
    k_gap = int(rng.integers(0, n_docks - 1))
    reserved = float(dock_xs[k_gap] + dock_xs[k_gap + 1]) / 2  # a bay between two docks
    rules.append(
        _rule("dock-reserved", RuleKind.AVOID_ZONE, box(reserved - 0.9, wall, reserved + 0.9, 2.4), "Reserved dock bay")
    )
    rules.append(_rule("main-road", RuleKind.TWO_WAY_ROAD, box(4.0, 3.0, W - 9.5, 5.4), "Main road", direction=EAST))

    # Rack rows with aisles between them; two cross aisles cut through the rows.
    lo, hi = rack_x0 + 6.0, rack_x1 - 6.0
    cross = sorted(rng.uniform(lo, hi, 2)) if hi > lo else [lo, lo]  # the narrowest sites: thirds below
    if cross[1] - cross[0] < 6.0:
        cross = [rack_x0 + (rack_x1 - rack_x0) / 3, rack_x0 + 2 * (rack_x1 - rack_x0) / 3]
    cross_w = 2.4
    y = field_y0
    aisle = 0
    rack_depth = 1.0
    while y + rack_depth <= field_y1:
        segments = [
            (rack_x0, cross[0] - cross_w / 2),
            (cross[0] + cross_w / 2, cross[1] - cross_w / 2),
            (cross[1] + cross_w / 2, rack_x1),
        ]
        for x0, x1 in segments:
            p.fill(x0, y, x1, y + rack_depth)
        y += rack_depth
        width = float(rng.uniform(1.9, 2.4))
        if y + width + rack_depth > field_y1:
            break
        aisle += 1
        direction = EAST if aisle % 2 else WEST
        rules.append(
            _rule(
                f"aisle-{aisle}",
                RuleKind.ONE_WAY_ROAD,
                box(rack_x0, y, rack_x1, y + width),
                f"Aisle {aisle}",
                direction=direction,
            )
        )
        cy = round(y + width / 2, 2)
        pois.append(PointOfInterest(f"rack-{aisle}a", round(rack_x0 + 3.0, 2), cy, "rack"))
        pois.append(PointOfInterest(f"rack-{aisle}b", round(rack_x1 - 3.0, 2), cy, "rack"))
        y += width
    for k, (cx, heading) in enumerate(zip(cross, (NORTH, SOUTH), strict=True), start=1):
        lane = box(cx - cross_w / 2, field_y0, cx + cross_w / 2, field_y1)
        rules.append(_rule(f"cross-aisle-{k}", RuleKind.ONE_WAY_ROAD, lane, f"Cross aisle {k}", direction=heading))
    for k, cx in enumerate(cross, start=1):
        rules.append(
            _rule(
                f"junction-{k}",
                RuleKind.SPEED_LIMIT_ZONE,
                box(cx - 2.0, 2.9, cx + 2.0, field_y0 + 0.5),
                f"Junction {k}",
                max_speed=0.5,
            )
        )
    rules.append(
        _rule("north-road", RuleKind.ONE_WAY_ROAD, box(4.0, H - 4.2, W - 9.5, H - 2.2), "North road", direction=WEST)
    )
    rules.append(_rule("forklift-lane", RuleKind.AVOID_ZONE, box(3.2, field_y0, 4.6, H - 11.0), "Forklift lane"))

    # Charging area in the north-west.
    p.fill(wall, H - 10.5, 1.0, H - 3.0)  # charger back wall
    for k, cy in enumerate((H - 9.0, H - 7.0, H - 5.0), start=1):
        pois.append(PointOfInterest(f"charger-{k}", 1.8, cy, "charger"))
    rules.append(
        _rule(
            "charging-area",
            RuleKind.SPEED_LIMIT_ZONE,
            box(wall, H - 10.5, 3.5, H - 3.0),
            "Charging area",
            max_speed=0.5,
        )
    )
    rules.append(_rule("fire-exit", RuleKind.AVOID_ZONE, box(wall, 9.0, 2.5, 12.5), "Fire exit corridor"))

    # Pedestrian walkway between the racks and the assembly line.
    rules.append(
        _rule(
            "walkway",
            RuleKind.SPEED_LIMIT_ZONE,
            box(rack_x1 + 0.8, field_y0, rack_x1 + 2.6, H - 2.2),
            "Pedestrian walkway",
            max_speed=0.5,
        )
    )
    rules.append(
        _rule(
            "walkway-crossing",
            RuleKind.AVOID_ZONE,
            box(rack_x1 + 0.8, H / 2 - 1.0, rack_x1 + 2.6, H / 2 + 1.0),
            "Walkway gathering point",
        )
    )

    # Assembly line: a conveyor with one operator gap; crossing the line is to be avoided.
    gap_y = float(rng.uniform(H / 2 - 3.0, H / 2 + 3.0))
    p.fill(line_x - 0.3, field_y0, line_x + 0.3, gap_y - 1.1)
    p.fill(line_x - 0.3, gap_y + 1.1, line_x + 0.3, field_y1)
    rules.append(
        _rule(
            "assembly-line",
            RuleKind.AVOID_ZONE,
            box(line_x - 0.9, field_y0 - 0.5, line_x + 0.9, field_y1 + 0.5),
            "Assembly line (do not cross)",
        )
    )
    for k, sy in enumerate((field_y0 + 2.0, H / 2, field_y1 - 2.0), start=1):
        sy_r = round(float(sy), 2)
        p.fill(W - 4.2, sy_r - 0.6, W - 3.0, sy_r + 0.6)  # workstation bench
        pois.append(PointOfInterest(f"station-{k}", W - 5.6, sy_r, "station"))
    rules.append(
        _rule(
            "stations",
            RuleKind.SPEED_LIMIT_ZONE,
            box(line_x + 1.0, field_y0, W - 2.8, field_y1),
            "Assembly stations",
            max_speed=1.0,
        )
    )

    # Break area (pedestrians) in the north-east, with tables.
    p.fill(W - 4.5, H - 3.8, W - 3.3, H - 2.6)
    rules.append(_rule("break-area", RuleKind.AVOID_ZONE, box(W - 7.0, H - 5.0, W - wall, H - wall), "Break area"))

    grid = OccupancyGrid(p.cells, cfg.resolution, (0.0, 0.0), tuple(pois), name=f"warehouse-{cfg.seed}")
    spec = Spec(tuple(rules), name=f"warehouse-{cfg.seed}-sample")
    pairs = random_task_pairs(grid, cfg.n_tasks, rng)
    return Site(grid, spec, tasks_between(grid, pairs))
