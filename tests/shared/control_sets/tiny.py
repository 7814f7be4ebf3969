"""A tiny neighbourhood whose connection sets can be enumerated.

One speed, box x 1..2, y -1..1 (2 start classes x 48 box states), and of each class's feasible
connections only 6 are offered (a sub-library), so every subset of at most k per class can be
enumerated: 2 x C(6, <= k) subsets.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.spanning import NeighbourhoodGraph, neighbourhood_graph
from shared.control_sets.trajectories import Family, TrajectoryLibrary, build_library

TINY = Neighbourhood(step_m=1.0, speeds_mps=(1.0,), x_cells=(1, 2), y_cells=(-1, 1))
W = [1.0, 0.3, 0.3]


def tiny_library() -> TrajectoryLibrary:
    return build_library(TINY, Family(tangents=(0.5, 1.0), durations=(1.0, 1.3)))


def offer(lib: TrajectoryLibrary, seed: int, per_class: int = 6) -> NeighbourhoodGraph:
    rng = np.random.default_rng(seed)
    keep = np.zeros(lib.connections.count, dtype=np.bool_)
    for c in range(lib.neighbourhood.n_classes):
        keep[rng.choice(np.nonzero(lib.usable & (lib.connections.cls == c))[0], per_class, replace=False)] = True
    return neighbourhood_graph(dataclasses.replace(lib, feasible=lib.feasible & keep[:, None]), W)


def brute_force(graph: NeighbourhoodGraph, k: int) -> float:
    offered = [np.nonzero(np.isfinite(graph.cost) & (graph.library.connections.cls == c))[0] for c in range(2)]
    subsets = [[s for r in range(k + 1) for s in itertools.combinations(ids, r)] for ids in offered]
    best = np.inf
    for a in subsets[0]:
        for b in subsets[1]:
            chosen = np.zeros(graph.cost.shape[0], dtype=np.bool_)
            chosen[list(a) + list(b)] = True
            best = min(best, graph.t_error(chosen))
    return best
