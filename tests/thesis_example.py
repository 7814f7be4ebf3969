"""Thesis Fig. 4.3 (Examples 2 and 3) as a planner: undirected, every edge 1 s, c1 on s-2, c2 on 2-5::

    s ==c1== 2 ==c2== 5 --- 8 --- g
    |        |        |           |
    |        3 ------ 4           |
    |                             |
    a1 - a2 - a3 - a4 - a5 - a6 - a7    (the compliant detour, 8 edges)

P1 = s,2,5,8,g: phi = [1 1], t = 4.  P2 = s,2,3,4,5,8,g: phi = [1 0], t = 6.  P0 (detour): t = 8.
"""

from __future__ import annotations

import itertools

import numpy as np

from shared.contracts.common import LatticeSettings
from shared.lattice.config import LatticeConfig
from shared.lattice.graph import MotionGraph
from shared.planning import InProcessPlanner, Pose, Task
from shared.rules.features import explicit_feature_matrix
from shared.rules.model import Spec
from shared.sessions.local import LocalPlanner

S, V2, V3, V4, V5, V8, G = range(7)
DETOUR = [S, 7, 8, 9, 10, 11, 12, 13, G]
TASK = Task("s->g", Pose(S, 0), Pose(G, 0))


def example_planner(signs: tuple[int, int] = (1, 1)) -> InProcessPlanner:
    """The graph with c1 and c2 as penalties, or (``signs`` (1, -1)) c2 as a lane's reward."""
    und = [(S, V2), (V2, V5), (V2, V3), (V3, V4), (V4, V5), (V5, V8), (V8, G), *itertools.pairwise(DETOUR)]
    edges = und + [(b, a) for a, b in und]
    graph, order = MotionGraph.from_edges(14, [a for a, _ in edges], [b for _, b in edges], np.ones(len(edges)))
    phi = np.array([[{a, b} == {S, V2}, {a, b} == {V2, V5}] for a, b in edges], dtype=float)
    return InProcessPlanner(graph, explicit_feature_matrix(phi[order], list(signs), graph.edge_duration))


def example_session_planner(signs: tuple[int, int] = (1, 1)) -> LocalPlanner:
    """The same graph behind the session planner port (constraints c1, c2 of rules c1, c2)."""
    return LocalPlanner(
        example_planner(signs), Spec(()), map_hash="0" * 64, lattice=LatticeSettings.of(LatticeConfig())
    )
