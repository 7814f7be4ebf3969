"""Driving styles (thesis chapter 8): control sets of a state lattice learned from demonstrations.

``trajectories`` computes every connection's trajectory family and motion features, ``spanning``
the t-error (eq. 3.1) and the greedy spanner, ``mkscs`` the minimal k-spanning connection set by
mixed-integer programming, ``demonstrations`` the user model and the estimate ``w_hat`` (eqs.
8.9-8.11), ``lattice`` the map lattice of a control set, ``style`` the serialisable
:class:`DrivingStyle`, ``learning`` the whole learning pipeline.
"""

from shared.control_sets.demonstrations import DRIVERS, Demonstration, SimulatedDriver, estimate_weights
from shared.control_sets.lattice import LatticeBuilder, StyleLattice
from shared.control_sets.learning import learn_style
from shared.control_sets.mkscs import ControlSetSolution, solve_mkscs
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.spanning import greedy_spanner, neighbourhood_graph
from shared.control_sets.style import DrivingStyle
from shared.control_sets.trajectories import Family, TrajectoryLibrary, build_library

__all__ = [
    "DRIVERS",
    "ControlSetSolution",
    "Demonstration",
    "DrivingStyle",
    "Family",
    "LatticeBuilder",
    "Neighbourhood",
    "SimulatedDriver",
    "StyleLattice",
    "TrajectoryLibrary",
    "build_library",
    "estimate_weights",
    "greedy_spanner",
    "learn_style",
    "neighbourhood_graph",
    "solve_mkscs",
]
