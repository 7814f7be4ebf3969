"""Motion graphs: the spatio-temporal state lattice and the roadmap grid, one CSR graph type."""

from shared.lattice.build import build_lattice, build_roadmap
from shared.lattice.config import LatticeConfig, RoadmapConfig
from shared.lattice.graph import MotionGraph

__all__ = ["LatticeConfig", "MotionGraph", "RoadmapConfig", "build_lattice", "build_roadmap"]
