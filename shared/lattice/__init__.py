"""Motion graphs: the spatio-temporal state lattice and the roadmap grid, one CSR graph type."""

from shared.lattice.build import build_graph, build_lattice, build_roadmap
from shared.lattice.config import GraphConfig, LatticeConfig, RoadmapConfig
from shared.lattice.graph import MotionGraph

__all__ = [
    "GraphConfig",
    "LatticeConfig",
    "MotionGraph",
    "RoadmapConfig",
    "build_graph",
    "build_lattice",
    "build_roadmap",
]
