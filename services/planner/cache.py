"""The planner worker's cache: motion graphs per (map, lattice), feature matrices per spec version.

Spec versions on the same map and lattice share one graph; each version adds only its
feature matrix ``Phi``. The features of learning from corrections (cost-map cells of a given
side and motion primitives, thesis 9.1) depend on the graph only and are shared likewise.
Entries are kept least-recently-used first out within a byte budget (the newest always
stays); a graph is dropped with the last version that uses it. Each key is built once even
when several threads ask for it at the same time.
"""

from __future__ import annotations

import json
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

from shared.contracts.common import LatticeSettings
from shared.contracts.store import SpecVersionMsg
from shared.errors import InvalidInput
from shared.lattice import MotionGraph, build_graph
from shared.learning.corrections.features import CorrectionFeatures, correction_features
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.rules.geojson import spec_from_geojson
from shared.sessions.local import LocalPlanner, phi_bytes

SpecFetch = Callable[[str, int], SpecVersionMsg]
MapFetch = Callable[[str], OccupancyGrid]
GraphKey = tuple[str, str]  # (map hash, lattice settings as canonical JSON)
VersionKey = tuple[str, int, float | None]  # (spec id, version, cost-map cell side or None: the rules)
CellsKey = tuple[GraphKey, float]


@dataclass(frozen=True, eq=False)
class Cached:
    """One spec version ready to plan on."""

    version: SpecVersionMsg
    local: LocalPlanner
    graph_key: GraphKey
    nbytes: int  # of the feature matrix


def graph_key(map_hash: str, settings: LatticeSettings) -> GraphKey:
    """Versions with equal keys plan on the same graph (the features mode is not part of it)."""
    doc = settings.model_dump(mode="json")
    doc.pop("features")
    return map_hash, json.dumps(doc, sort_keys=True)


class PlannerCache:
    """Spec versions -> planners, within ``max_bytes`` of graphs and feature matrices."""

    def __init__(self, fetch_spec: SpecFetch, fetch_map: MapFetch, *, max_bytes: int) -> None:
        self._fetch_spec, self._fetch_map = fetch_spec, fetch_map
        self._max = max_bytes
        self._versions: OrderedDict[VersionKey, Cached] = OrderedDict()
        self._graphs: dict[GraphKey, MotionGraph] = {}
        self._cells: dict[CellsKey, tuple[CorrectionFeatures, InProcessPlanner]] = {}
        self._lock = threading.Lock()
        self._building: dict[object, threading.Lock] = {}

    @property
    def nbytes(self) -> int:
        with self._lock:
            return self._nbytes()

    def _nbytes(self) -> int:
        cells = sum(phi_bytes(p.features) for _, p in self._cells.values())
        return sum(c.nbytes for c in self._versions.values()) + sum(g.nbytes for g in self._graphs.values()) + cells

    def __len__(self) -> int:
        return len(self._versions)

    def spec_ids(self) -> set[str]:
        with self._lock:
            return {k[0] for k in self._versions}

    def _key_lock(self, key: object) -> threading.Lock:
        with self._lock:
            return self._building.setdefault(key, threading.Lock())

    def get(self, spec_id: str, version: int, cells_m: float | None = None) -> Cached:
        """The version's planner on its rules, or with ``cells_m`` on the corrections features."""
        key = (spec_id, version, cells_m)
        with self._lock:
            if key in self._versions:
                self._versions.move_to_end(key)
                return self._versions[key]
        with self._key_lock(key):  # one build per key; others wait for it
            with self._lock:
                if key in self._versions:
                    return self._versions[key]
            entry = self._build(spec_id, version, cells_m)
            with self._lock:
                self._versions[key] = entry
                self._evict()
            return entry

    def _graph(self, grid: OccupancyGrid, gkey: GraphKey, settings: LatticeSettings) -> MotionGraph:
        with self._key_lock(gkey):
            with self._lock:
                graph = self._graphs.get(gkey)
            if graph is None:
                graph = build_graph(grid, settings.config())
                with self._lock:
                    self._graphs[gkey] = graph
        return graph

    def _cell_planner(self, graph: MotionGraph, gkey: GraphKey, cells_m: float) -> InProcessPlanner:
        key = (gkey, cells_m)
        with self._key_lock(key):
            with self._lock:
                hit = self._cells.get(key)
            if hit is None:
                cf = correction_features(graph, cells_m)
                hit = (cf, InProcessPlanner(graph, cf.matrix()))
                with self._lock:
                    self._cells[key] = hit
        return hit[1]

    def _build(self, spec_id: str, version: int, cells_m: float | None = None) -> Cached:
        v = self._fetch_spec(spec_id, version)
        grid = self._fetch_map(v.map_hash)
        if grid.content_hash() != v.map_hash:
            raise InvalidInput("map_hash", "the hash of the map the spec version was written for", v.map_hash)
        spec = spec_from_geojson(v.geojson)
        started = time.perf_counter()
        gkey = graph_key(v.map_hash, v.lattice)
        graph = self._graph(grid, gkey, v.lattice)
        if cells_m is None:
            planner = InProcessPlanner(graph, feature_matrix(graph, spec, mode=v.lattice.features))
            cells, nbytes = None, phi_bytes(planner.features)
        else:
            planner = self._cell_planner(graph, gkey, cells_m)
            cells, nbytes = self._cells[(gkey, cells_m)][0], 0  # counted once, with the graph
        local = LocalPlanner(
            planner,
            spec,
            map_hash=v.map_hash,
            lattice=v.lattice,
            build_s=graph.build_seconds + time.perf_counter() - started,
            cells=cells,
        )
        return Cached(v, local, gkey, nbytes)

    def _evict(self) -> None:
        while len(self._versions) > 1 and self._nbytes() > self._max:
            _, old = self._versions.popitem(last=False)
            if not any(c.graph_key == old.graph_key for c in self._versions.values()):
                self._graphs.pop(old.graph_key, None)
                for key in [k for k in self._cells if k[0] == old.graph_key]:
                    self._cells.pop(key)
