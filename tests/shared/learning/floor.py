"""An open 8 m x 4 m floor as a small state lattice, shared by the correction and unified tests::

y=4 +--------------------------------+
    |          +------+              |   "block": 3.5..4.5 m x 1.0..3.0 m (hidden from the spec)
    |  start   |block |       goal   |   "corner": an avoid zone at 0..1 m x 3..4 m
    |          +------+              |
y=0 +--------------------------------+
    x=0                              x=8
"""

from __future__ import annotations

from functools import cache

import numpy as np
from shapely.geometry import box

from shared.lattice import LatticeConfig, MotionGraph, build_lattice
from shared.maps.grid import OccupancyGrid
from shared.planning import Pose, Task
from shared.rules.model import Rule, RuleKind, Spec

BLOCK = box(3.5, 1.0, 4.5, 3.0)
CORNER = Rule("corner", RuleKind.AVOID_ZONE, box(0.0, 3.0, 1.0, 4.0))
ACROSS = Task("across", Pose(0.75, 2.25, heading=0), Pose(7.25, 2.25))


@cache
def floor() -> MotionGraph:
    grid = OccupancyGrid(np.zeros((40, 80), dtype=np.int8), 0.1)
    return build_lattice(grid, LatticeConfig(step_m=0.5, speeds_mps=(0.0, 0.5, 1.0), footprint_radius_m=0.0))


def spec(*rules: Rule) -> Spec:
    return Spec((CORNER, *rules), "floor")
