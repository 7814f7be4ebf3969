"""A 3 x 3 grid graph for learning from corrections, small enough to enumerate every path::

6 - 7 - 8        cells = vertices (a 3 x 3 cost map); edge u -> v drives 0.5 m in cell u
|   |   |        and 0.5 m in cell v; horizontal moves are primitive b1, vertical ones b2;
3 - 4 - 5        every edge takes 1 s.
|   |   |
0 - 1 - 2
"""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np

from shared.lattice.graph import MotionGraph
from shared.learning.corrections.features import CorrectionFeatures, CostMap
from shared.planning import InProcessPlanner, Pose, Task

N = 3


def grid3() -> tuple[InProcessPlanner, CorrectionFeatures, list[tuple[int, int]]]:
    """The planner over the correction features, the features, and the edge list in graph order."""
    und = [(r * N + c, r * N + c + 1) for r in range(N) for c in range(N - 1)]
    und += [(r * N + c, (r + 1) * N + c) for r in range(N - 1) for c in range(N)]
    edges = und + [(b, a) for a, b in und]
    graph, order = MotionGraph.from_edges(N * N, [a for a, _ in edges], [b for _, b in edges], np.ones(len(edges)))
    env = np.zeros((len(edges), N * N))
    for k, (a, b) in enumerate(edges):
        env[k, a] += 0.5
        env[k, b] += 0.5
    motion = np.array([0 if abs(a - b) == 1 else 1 for a, b in edges])
    rc = np.array([(v // N, v % N) for v in range(N * N)])
    cmap = CostMap((0.0, 0.0), 1.0, (N, N), rc, np.arange(N * N).reshape(N, N))
    features = CorrectionFeatures.explicit(env[order], motion[order], graph.edge_duration, cmap)
    return InProcessPlanner(graph, features.matrix()), features, [edges[i] for i in order]


def task(s: int, g: int) -> Task:
    return Task(f"{s}->{g}", Pose(s, 0), Pose(g, 0))


def all_paths(s: int, g: int) -> list[list[tuple[int, int]]]:
    """Every simple path from s to g as its list of (u, v) moves."""
    grid = nx.grid_2d_graph(N, N)
    graph = nx.relabel_nodes(grid, {(r, c): r * N + c for r, c in grid.nodes})
    return [list(itertools.pairwise(p)) for p in nx.all_simple_paths(graph, s, g)]


def move_cost(moves: list[tuple[int, int]], w: np.ndarray, u: np.ndarray) -> float:
    """Eq. 9.5 for a path given as moves: 0.5 (w_a + w_b) per move plus 1 s times its primitive's u."""
    return float(sum(0.5 * (w[a] + w[b]) + (u[0] if abs(a - b) == 1 else u[1]) for a, b in moves))
