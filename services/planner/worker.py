"""A planner worker: plans batches on the lattice of one (map, spec version) at a time.

Maps and specs are fetched from spec_store on first use; the motion graph and feature
matrix are cached per (map hash, spec id, version), least recently used first out once the
cache holds more than its byte budget.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import zenoh
from prometheus_client import CollectorRegistry, Gauge, Histogram

from services.bus.rpc import request
from shared import keys
from shared.errors import InvalidInput
from shared.lattice import LatticeConfig, build_lattice
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.rules.geojson import spec_from_geojson
from shared.rules.model import Spec
from shared.wire import PlanRequest, grid_from_wire, plan_reply

Fetch = Callable[[str, str, int], tuple[OccupancyGrid, Spec]]
CacheKey = tuple[str, str, int]


@dataclass(frozen=True, eq=False)
class _Entry:
    planner: InProcessPlanner
    nbytes: int


def planner_bytes(p: InProcessPlanner) -> int:
    phi = p.features.phi
    return p.graph.nbytes + int(phi.data.nbytes + phi.indices.nbytes + phi.indptr.nbytes)


class PlannerCache:
    """LRU of in-process planners with a byte budget (the newest entry always stays)."""

    def __init__(self, fetch: Fetch, *, max_bytes: int, lattice: LatticeConfig) -> None:
        self._fetch = fetch
        self._max = max_bytes
        self._lattice = lattice
        self._entries: OrderedDict[CacheKey, _Entry] = OrderedDict()
        self._lock = threading.Lock()

    @property
    def nbytes(self) -> int:
        return sum(e.nbytes for e in self._entries.values())

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, map_hash: str, spec_id: str, version: int) -> InProcessPlanner:
        key = (map_hash, spec_id, version)
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
                return self._entries[key].planner
        grid, spec = self._fetch(map_hash, spec_id, version)
        if grid.content_hash() != map_hash:
            raise InvalidInput("map_hash", "the hash of the map the spec version was written for", map_hash)
        graph = build_lattice(grid, self._lattice)
        planner = InProcessPlanner(graph, feature_matrix(graph, spec))
        with self._lock:
            self._entries[key] = _Entry(planner, planner_bytes(planner))
            while len(self._entries) > 1 and self.nbytes > self._max:
                self._entries.popitem(last=False)
        return planner


class PlanHandler:
    """Decode a :class:`PlanRequest`, plan it with the cached planner, encode the results."""

    def __init__(self, cache: PlannerCache, registry: CollectorRegistry | None = None) -> None:
        self.cache = cache
        self._batch = (
            Histogram(
                "prefleet_planner_batch_plans",
                "Plans per batch",
                buckets=(1, 5, 10, 25, 50, 100, 250, 500, 1000),
                registry=registry,
            )
            if registry
            else None
        )
        self._per_plan = (
            Histogram(
                "prefleet_planner_plan_seconds",
                "Seconds per plan within a batch",
                buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1.0),
                registry=registry,
            )
            if registry
            else None
        )
        self._cache_bytes = (
            Gauge("prefleet_planner_cache_bytes", "Bytes of cached motion graphs", registry=registry)
            if registry
            else None
        )

    def __call__(self, payload: bytes | None) -> bytes:
        req = PlanRequest.from_wire(payload)
        planner = self.cache.get(req.map_hash, req.spec_id, req.spec_version)
        if req.weights.shape[1] != planner.dim:
            raise InvalidInput("weights", f"rows of {planner.dim} weights (the spec's constraints)", req.weights.shape)
        started = time.perf_counter()
        results = planner.plan_batch(req.tasks, req.weights)
        n = len(req.tasks) * req.weights.shape[0]
        if self._batch is not None and self._per_plan is not None and self._cache_bytes is not None:
            self._batch.observe(n)
            self._per_plan.observe((time.perf_counter() - started) / n)
            self._cache_bytes.set(self.cache.nbytes)
        return plan_reply(results)


def store_fetch(session: zenoh.Session, site: str, timeout_s: float) -> Fetch:
    """Fetch a map and a spec version from spec_store over the bus."""

    def fetch(map_hash: str, spec_id: str, version: int) -> tuple[OccupancyGrid, Spec]:
        grid_doc = request(session, keys.store(site, "map/get"), {"map_hash": map_hash}, timeout=timeout_s)["map"]
        v = request(session, keys.store(site, "spec/get"), {"spec_id": spec_id, "version": version}, timeout=timeout_s)
        return grid_from_wire(grid_doc), spec_from_geojson(v["version"]["geojson"])

    return fetch
