"""The planner worker's cache: motion graphs per (map, lattice), feature matrices per spec version.

Spec versions on the same map and lattice share one graph; each version adds only its
feature matrix ``Phi``. A request that names a robot type's style version plans on the lattice
of that style's control set (learned or full) on the version's map instead, cached per (map,
style version, control set) like any other graph. The features of learning from corrections
(cost-map cells of a given side and motion primitives, thesis 9.1) depend on the graph only and
are shared likewise. Entries are kept least-recently-used first out within a byte budget (the
newest always stays); a graph is dropped with the last version that uses it. Each key is built
once even when several threads ask for it at the same time.
"""

from __future__ import annotations

import json
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

from shared.contracts.common import LatticeSettings
from shared.contracts.planner import StyleRef
from shared.contracts.store import SpecVersionMsg
from shared.control_sets.learning import control_set_lattice
from shared.control_sets.style import DrivingStyle
from shared.errors import InvalidInput, NotFound
from shared.lattice import MotionGraph, build_graph
from shared.learning.corrections.features import CorrectionFeatures, correction_features
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner, Pose
from shared.planning.guide import GoalGuide, floor_key
from shared.planning.memo import PLAN_MEMO_ENTRIES
from shared.rules.features import FeatureMatrix, feature_matrix
from shared.rules.geojson import spec_from_geojson
from shared.sessions.local import LocalPlanner, phi_bytes

SpecFetch = Callable[[str, int], SpecVersionMsg]
MapFetch = Callable[[str], OccupancyGrid]
StyleFetch = Callable[[str, int], DrivingStyle]
GraphKey = tuple[str, str]  # (map hash, lattice settings as canonical JSON, or the style's name)
VersionKey = tuple[str, int, str, float | None]  # (spec id, version, style or "", cost-map cell side or None)
CellsKey = tuple[GraphKey, float]


@dataclass(frozen=True, eq=False)
class Cached:
    """One spec version ready to plan on."""

    version: SpecVersionMsg
    local: LocalPlanner
    graph_key: GraphKey
    nbytes: int  # of the feature matrix


def style_name(style: StyleRef | None) -> str:
    return "" if style is None else f"style:{style.robot_type}@{style.version}:{style.control_set}"


def graph_key(map_hash: str, settings: LatticeSettings, style: StyleRef | None = None) -> GraphKey:
    """Versions with equal keys plan on the same graph (the features mode is not part of it)."""
    doc = settings.model_dump(mode="json")
    doc.pop("features")
    if style is not None:  # a style's lattice depends on the footprint only of the site's settings
        return map_hash, f"{style_name(style)}:{settings.footprint_radius_m!r}"
    return map_hash, json.dumps(doc, sort_keys=True)


def no_styles(robot_type: str, version: int) -> DrivingStyle:
    raise NotFound("robot type style", f"{robot_type}@{version}")


class PlannerCache:
    """Spec versions -> planners, within ``max_bytes`` of graphs and feature matrices."""

    def __init__(
        self, fetch_spec: SpecFetch, fetch_map: MapFetch, fetch_style: StyleFetch = no_styles, *, max_bytes: int
    ) -> None:
        self._fetch_spec, self._fetch_map, self._fetch_style = fetch_spec, fetch_map, fetch_style
        self._max = max_bytes
        self._versions: OrderedDict[VersionKey, Cached] = OrderedDict()
        self._graphs: dict[GraphKey, MotionGraph] = {}
        self._cells: dict[CellsKey, tuple[CorrectionFeatures, InProcessPlanner]] = {}
        self._guides: dict[tuple[GraphKey, bytes], GoalGuide] = {}
        self._lock = threading.Lock()
        self._building: dict[object, threading.Lock] = {}
        self._gone = [0, 0]  # memo hits and misses of evicted planners

    @property
    def nbytes(self) -> int:
        with self._lock:
            return self._nbytes()

    def _nbytes(self) -> int:
        cells = sum(phi_bytes(p.features) + p.guide.nbytes for _, p in self._cells.values())
        guides = sum(g.nbytes for g in self._guides.values())
        versions = sum(c.nbytes for c in self._versions.values())
        return versions + sum(g.nbytes for g in self._graphs.values()) + cells + guides

    def __len__(self) -> int:
        return len(self._versions)

    def memo_counts(self) -> tuple[int, int]:
        """Hits and misses of the plan memos (shared.planning.memo) since the cache was made."""
        with self._lock:
            live = {id(c.local.planner): c.local.planner for c in self._versions.values()}
            live.update({id(p): p for _, p in self._cells.values()})
            hits = self._gone[0] + sum(p.memo.hits for p in live.values())
            return hits, self._gone[1] + sum(p.memo.misses for p in live.values())

    def _forget(self, planner: InProcessPlanner) -> None:
        self._gone[0] += planner.memo.hits
        self._gone[1] += planner.memo.misses

    def spec_ids(self) -> set[str]:
        with self._lock:
            return {k[0] for k in self._versions}

    def grid(self, map_hash: str) -> OccupancyGrid:
        """A stored map, checked against its hash (not cached: styles are learned rarely)."""
        grid = self._fetch_map(map_hash)
        if grid.content_hash() != map_hash:
            raise InvalidInput("map_hash", "the hash of a stored map", map_hash)
        return grid

    def _key_lock(self, key: object) -> threading.Lock:
        with self._lock:
            return self._building.setdefault(key, threading.Lock())

    def get(self, spec_id: str, version: int, style: StyleRef | None = None, cells_m: float | None = None) -> Cached:
        """The version's planner on its rules (on a style's lattice with ``style``), or with
        ``cells_m`` on the corrections features."""
        key = (spec_id, version, style_name(style), cells_m)
        with self._lock:
            if key in self._versions:
                self._versions.move_to_end(key)
                return self._versions[key]
        with self._key_lock(key):  # one build per key; others wait for it
            with self._lock:
                if key in self._versions:
                    return self._versions[key]
            entry = self._build(spec_id, version, style, cells_m)
            with self._lock:
                self._versions[key] = entry
                self._evict()
            return entry

    def _graph(
        self, grid: OccupancyGrid, gkey: GraphKey, settings: LatticeSettings, style: StyleRef | None
    ) -> MotionGraph:
        with self._key_lock(gkey):
            with self._lock:
                graph = self._graphs.get(gkey)
            if graph is None:
                if style is None:
                    graph = build_graph(grid, settings.config())
                else:
                    driving = self._fetch_style(style.robot_type, style.version)
                    graph = control_set_lattice(
                        driving, grid, style.control_set, footprint_radius_m=settings.footprint_radius_m
                    ).graph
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
                hit = (cf, InProcessPlanner(graph, cf.matrix(), memo=PLAN_MEMO_ENTRIES))
                with self._lock:
                    self._cells[key] = hit
        return hit[1]

    def _guide(self, graph: MotionGraph, gkey: GraphKey, features: FeatureMatrix) -> tuple[GoalGuide, bool]:
        """The A* guide of a graph and floor (shared by the versions that differ only in weights),
        and whether it was made now."""
        floor = InProcessPlanner.floor_of(graph, features)
        key = (gkey, floor_key(floor))
        with self._lock:
            guide = self._guides.get(key)
            if guide is not None:
                return guide, False
            rev_edge, rev_indptr = graph.reverse_index
            guide = self._guides[key] = GoalGuide(floor, rev_indptr, rev_edge, graph.edge_src)
            return guide, True

    def _build(self, spec_id: str, version: int, style: StyleRef | None, cells_m: float | None = None) -> Cached:
        v = self._fetch_spec(spec_id, version)
        grid = self._fetch_map(v.map_hash)
        if grid.content_hash() != v.map_hash:
            raise InvalidInput("map_hash", "the hash of the map the spec version was written for", v.map_hash)
        spec = spec_from_geojson(v.geojson)
        started = time.perf_counter()
        gkey = graph_key(v.map_hash, v.lattice, style)
        graph = self._graph(grid, gkey, v.lattice, style)
        if cells_m is None:
            features = feature_matrix(graph, spec, mode=v.lattice.features)
            guide, fresh = self._guide(graph, gkey, features)
            planner = InProcessPlanner(graph, features, memo=PLAN_MEMO_ENTRIES, guide=guide)
            cells, nbytes = None, phi_bytes(planner.features)
            if fresh:  # tasks run between the map's points of interest: their heuristics off the request path
                goals = [Pose(p.x, p.y) for p in grid.points_of_interest]
                threading.Thread(target=planner.guide_goals, args=(goals,), name="guide", daemon=True).start()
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
            if old.local.cells is None:
                self._forget(old.local.planner)
            used = {id(c.local.planner.guide) for c in self._versions.values()}
            for gone in [k for k, g in self._guides.items() if id(g) not in used]:
                del self._guides[gone]
            if not any(c.graph_key == old.graph_key for c in self._versions.values()):
                self._graphs.pop(old.graph_key, None)
                for key in [k for k in self._cells if k[0] == old.graph_key]:
                    self._forget(self._cells.pop(key)[1])
