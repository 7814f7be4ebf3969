"""Shared fixtures: the bundled warehouse and its lattice are built once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.lattice import LatticeConfig, MotionGraph, build_lattice
from shared.planning import InProcessPlanner
from shared.rules.features import FeatureMatrix, feature_matrix
from shared.sites.site import Site
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

REPO = Path(__file__).resolve().parents[1]
REFERENCE_DEPOT = REPO.parent / "shared" / "data" / "depot"


@pytest.fixture(scope="session")
def warehouse() -> Site:
    return generate_warehouse(WarehouseConfig(seed=7, n_tasks=8))


@pytest.fixture(scope="session")
def warehouse_lattice(warehouse: Site) -> MotionGraph:
    return build_lattice(warehouse.grid, LatticeConfig())


@pytest.fixture(scope="session")
def warehouse_features(warehouse: Site, warehouse_lattice: MotionGraph) -> FeatureMatrix:
    return feature_matrix(warehouse_lattice, warehouse.spec)


@pytest.fixture(scope="session")
def warehouse_planner(warehouse_lattice: MotionGraph, warehouse_features: FeatureMatrix) -> InProcessPlanner:
    return InProcessPlanner(warehouse_lattice, warehouse_features)
