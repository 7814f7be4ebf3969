"""A planner worker's operations: plans, constraints, path evaluation, entropy ratios, snapping.

The worker is the only kind of process that builds motion graphs and feature matrices; it
fetches maps and spec versions from spec_store on first use and keeps them in a
:class:`~services.planner.cache.PlannerCache`. A spec announcement for a spec the worker
already serves pre-builds the new version in the background, so that robots re-planned on
it do not wait for the build.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from typing import Any

import numpy as np
import zenoh
from prometheus_client import CollectorRegistry, Gauge, Histogram
from prometheus_client.core import CounterMetricFamily
from prometheus_client.registry import Collector

from services.bus.rpc import BusClient
from services.planner.cache import Cached, PlannerCache
from shared import keys
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts import store as st
from shared.contracts.base import Contract, decode
from shared.contracts.common import PlanResultMsg
from shared.contracts.events import SpecAnnouncement
from shared.control_sets.demonstrations import demonstration_from_poses
from shared.control_sets.learning import learn_style
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.style import DrivingStyle
from shared.control_sets.trajectories import Family, build_library
from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid

log = logging.getLogger(__name__)
MILP_MAX_VARIABLES = 60_000  # larger control-set programs use the greedy set (as the experiment does)


class MemoCounts(Collector):
    """``prefleet_planner_memo_hits_total`` and ``_misses_total``: plans found in the worker's memo and
    plans searched, since start (counters read from the cache when scraped)."""

    def __init__(self, cache: PlannerCache) -> None:
        self.cache = cache

    def collect(self) -> Iterator[CounterMetricFamily]:
        hits, misses = self.cache.memo_counts()
        yield CounterMetricFamily("prefleet_planner_memo_hits", "Plans found in the memo since start", value=hits)
        yield CounterMetricFamily("prefleet_planner_memo_misses", "Plans searched since start", value=misses)


Gone = Callable[[], str | None]  # why the caller of a request is gone, or None while it waits
OwnerWatch = Callable[[str], AbstractContextManager[Gone]]


class StyleJobOwners:
    """Whether the caller of a style learning request still waits: it holds the liveliness token
    ``alive/style-job/<owner>`` (:func:`shared.keys.style_job`) for as long as it does. A gateway
    that stops, dies or gives up on the request drops it, and the worker stops learning within one
    planned drive instead of occupying itself for minutes for nobody."""

    def __init__(self, session: zenoh.Session, site: str, query_timeout_s: float = 5.0) -> None:
        self.session, self.site, self.query_timeout_s = session, site, query_timeout_s

    @contextmanager
    def watch(self, owner: str) -> Iterator[Gone]:
        key = keys.style_job(self.site, owner)
        dropped = threading.Event()

        def on_token(sample: zenoh.Sample) -> None:  # zenoh callback: only set the event
            if sample.kind == zenoh.SampleKind.DELETE:
                dropped.set()

        sub = self.session.liveliness().declare_subscriber(key, on_token)
        try:
            # declared first, then asked: a token dropped in between is seen by the subscriber
            if not any(r.ok is not None for r in self.session.liveliness().get(key, timeout=self.query_timeout_s)):
                dropped.set()  # the caller was gone before the worker started
            yield lambda: f"its caller (token {owner}) is gone" if dropped.is_set() else None
        finally:
            sub.undeclare()  # type: ignore[no-untyped-call]


@contextmanager
def always_waiting(owner: str) -> Iterator[Gone]:
    """An owner watch for a worker without a bus (tests): the caller is never gone."""
    yield lambda: None


class PlannerOps:
    """The handlers of one worker over its cache; ``owners`` watches style jobs' callers."""

    def __init__(
        self, cache: PlannerCache, registry: CollectorRegistry | None = None, owners: OwnerWatch = always_waiting
    ) -> None:
        self.cache = cache
        self.owners = owners
        self._metrics = None
        if registry is not None:
            batch = Histogram(
                "prefleet_planner_batch_plans",
                "Plans per batch",
                buckets=(1, 5, 10, 25, 50, 100, 250, 500, 1000),
                registry=registry,
            )
            per_plan = Histogram(
                "prefleet_planner_plan_seconds",
                "Seconds per plan within a batch",
                buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1.0),
                registry=registry,
            )
            nbytes = Gauge("prefleet_planner_cache_bytes", "Bytes of cached graphs and features", registry=registry)
            registry.register(MemoCounts(cache))
            self._metrics = (batch, per_plan, nbytes)

    def handlers(self) -> dict[ops.Op[Any, Any], Callable[[Any], Contract]]:
        return {
            ops.PLAN: self.plan,
            ops.CONSTRAINTS: self.constraints,
            ops.EVALUATE: self.evaluate,
            ops.ENTROPY: self.entropy,
            ops.LEARN_STYLE: self.learn_style,
            ops.SNAP: self.snap,
            ops.COST_MAP: self.cost_map,
        }

    def _get(self, ref: pl.SpecRef) -> Cached:
        entry = self.cache.get(ref.spec_id, ref.spec_version, ref.style, ref.cells_m)
        if self._metrics is not None:
            self._metrics[2].set(self.cache.nbytes)
        return entry

    def plan(self, req: pl.PlanBatch) -> pl.PlanBatchReply:
        entry = self._get(req.spec)
        dim = entry.local.dim
        if req.weights.shape[1] != dim or req.weights.shape[0] == 0:
            raise InvalidInput("weights", f"rows of {dim} weights (the spec's constraints)", list(req.weights.shape))
        n = len(req.tasks) * req.weights.shape[0]
        if n > pl.MAX_PLANS:
            raise InvalidInput("weights", f"at most {pl.MAX_PLANS} plans (tasks x weight rows) per batch", n)
        started = time.perf_counter()
        results = entry.local.plan_batch([t.task() for t in req.tasks], req.weights)
        if self._metrics is not None:
            self._metrics[0].observe(n)
            self._metrics[1].observe((time.perf_counter() - started) / n)
        return pl.PlanBatchReply(results=[[PlanResultMsg.of(r) for r in row] for row in results])

    def constraints(self, req: pl.ConstraintsGet) -> pl.ConstraintsReply:
        return self._get(req.spec).local.constraints()

    def evaluate(self, req: pl.Evaluate) -> pl.EvaluateReply:
        paths = [(p.task_id, p.edges) for p in req.paths]
        return pl.EvaluateReply(paths=self._get(req.spec).local.evaluate_edges(paths, req.weights))

    def entropy(self, req: pl.Entropy) -> pl.EntropyReply:
        return pl.EntropyReply(ratios=self._get(req.spec).local.entropy_ratios(req.weights))

    def learn_style(self, req: pl.StyleLearn) -> pl.StyleLearnReply:
        """A driving style from demonstrations on a stored map (thesis 8.2.5, :func:`learn_style`)."""
        grid = self.cache.grid(req.map_hash)
        nb = Neighbourhood(step_m=1.0) if req.neighbourhood is None else Neighbourhood.from_dict(req.neighbourhood)
        family = Family() if req.family is None else Family.from_dict(req.family)
        library = build_library(nb, family)
        demos = []
        for i, poses in enumerate(req.demonstrations):
            try:
                demos.append(demonstration_from_poses(poses, library))
            except InvalidInput as exc:
                raise InvalidInput(f"demonstrations[{i}].{exc.field}", exc.expected or "", exc.got) from None
        with self.owners(req.owner) if req.owner is not None else always_waiting("") as gone:
            style, _, _ = learn_style(
                req.name,
                grid,
                demos,
                library=library,
                k=req.k,
                rng=np.random.default_rng(req.seed),
                samples=req.samples,
                time_limit_s=req.time_limit_s,
                max_variables=MILP_MAX_VARIABLES,
                gone=gone,
            )
        return pl.StyleLearnReply(style=style.to_dict())

    def snap(self, req: pl.Snap) -> pl.SnapReply:
        """An operator's correction as a lattice path under the request's weights (thesis 9.1)."""
        local = self._get(req.spec).local
        r = local.snap(req.task.task(), req.weights, via=req.via, drawn=req.drawn, shown=req.shown, edges=req.edges)
        return pl.SnapReply(result=PlanResultMsg.of(r))

    def cost_map(self, req: pl.CostMapGet) -> pl.CostMapMsg:
        return self._get(req.spec).local.cost_map()


class Prewarm:
    """Builds announced versions of the specs this worker serves, one at a time, off the Zenoh thread."""

    def __init__(self, cache: PlannerCache) -> None:
        self.cache = cache
        self._queue: queue.Queue[tuple[str, int] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="prewarm", daemon=True)

    def __enter__(self) -> Prewarm:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._queue.put(None)
        self._thread.join(timeout=5)

    def on_announcement(self, sample: zenoh.Sample) -> None:
        """Zenoh callback: only hand the work on."""
        try:
            note = decode(sample.payload.to_bytes(), SpecAnnouncement)
        except Exception as exc:  # a garbled announcement is ignored
            log.warning("ignored a spec announcement on %s: %s", sample.key_expr, exc)
            return
        if note.spec_id in self.cache.spec_ids():
            self._queue.put((note.spec_id, note.version))

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            try:
                self.cache.get(*item)
                log.info("pre-built spec %s version %d", *item)
            except Exception as exc:  # the request that needs it will report the error
                log.warning("could not pre-build spec %s version %d: %s", item[0], item[1], exc)


def store_fetchers(
    client: BusClient,
) -> tuple[Callable[[str, int], st.SpecVersionMsg], Callable[[str], OccupancyGrid], Callable[[str, int], DrivingStyle]]:
    """Fetch spec versions, maps and robot types' styles from spec_store over the bus."""

    def fetch_spec(spec_id: str, version: int) -> st.SpecVersionMsg:
        return client(ops.SPEC_GET, st.SpecGet(spec_id=spec_id, version=version))

    def fetch_map(map_hash: str) -> OccupancyGrid:
        return client(ops.MAP_GET, st.MapGet(map_hash=map_hash)).map.grid()

    def fetch_style(robot_type: str, version: int) -> DrivingStyle:
        doc = client(ops.STYLE_GET, st.StyleGet(robot_type=robot_type, version=version)).style
        return DrivingStyle.from_dict(doc)

    return fetch_spec, fetch_map, fetch_style
