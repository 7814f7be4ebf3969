"""The worker pool as a :class:`~shared.planning.protocol.Planner`, for learner and gateway.

Workers are discovered by their liveliness tokens (history on, so workers that were up
before the pool are seen too). A batch is split along its larger dimension into about two
chunks per live worker (fewer while other batches are in flight); each chunk goes to the
worker with the fewest chunks in flight. When
a worker's token disappears its in-flight requests are cancelled and re-sent elsewhere, as
are requests that time out; errors a worker *answers* (bad input, unreachable goals) are not
retried, because another worker would answer the same.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt
import zenoh
from prometheus_client import CollectorRegistry, Counter, Gauge

from services.bus.rpc import call_raw, origin
from shared import keys
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts.base import ENVELOPE_FIELDS, decode_reply, encode
from shared.contracts.common import TaskMsg
from shared.contracts.ops import Op, Rep, Req
from shared.errors import BadReply, InvalidInput, Unavailable
from shared.planning.task import PlanResult, Task

log = logging.getLogger(__name__)


def _cancel_all(tokens: set[zenoh.CancellationToken]) -> None:
    for t in tokens:
        t.cancel()  # type: ignore[no-untyped-call]


CHUNK_TIMEOUT_S = 60.0
"""Seconds a planner worker may take for one chunk before the chunk is sent to another worker."""


class WorkerPool:
    """Live planner workers of a site and the requests in flight to each."""

    def __init__(
        self,
        session: zenoh.Session,
        site: str,
        *,
        timeout_s: float = CHUNK_TIMEOUT_S,
        attempts: int = 4,
        registry: CollectorRegistry | None = None,
    ) -> None:
        self._session = session
        self._site = site
        self.timeout_s = timeout_s
        self.attempts = attempts
        self.resent = 0  # chunks re-sent after a worker died or timed out
        self._cond = threading.Condition()
        self._inflight: dict[str, int] = {}
        self._tokens: dict[str, set[zenoh.CancellationToken]] = {}
        self._executor = ThreadPoolExecutor(max_workers=32, thread_name_prefix="pool")
        self._live = (
            Gauge("prefleet_planner_workers_live", "Live planner workers", registry=registry) if registry else None
        )
        self._resent = (
            Counter("prefleet_pool_resent", "Chunks re-sent to another worker", registry=registry) if registry else None
        )
        self._sub = session.liveliness().declare_subscriber(
            keys.alive_all(site, "planner"), self._on_token, history=True
        )

    def close(self) -> None:
        self._sub.undeclare()  # type: ignore[no-untyped-call]
        self._executor.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- liveliness (zenoh callback: never blocks) ---------------------------------------
    def _on_token(self, sample: zenoh.Sample) -> None:
        worker = keys.last_segment(str(sample.key_expr))
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT:
                self._inflight.setdefault(worker, 0)
                self._tokens.setdefault(worker, set())
            else:
                self._inflight.pop(worker, None)
                doomed = self._tokens.pop(worker, set())
                if doomed:  # cancelling may wait for callbacks: do it off the zenoh thread
                    threading.Thread(target=_cancel_all, args=(doomed,), daemon=True).start()
            if self._live is not None:
                self._live.set(len(self._inflight))
            self._cond.notify_all()

    @property
    def workers(self) -> list[str]:
        with self._cond:
            return sorted(self._inflight)

    @property
    def in_flight(self) -> int:
        """Chunks sent and not answered yet, over all workers."""
        with self._cond:
            return sum(self._inflight.values())

    def wait_for_workers(self, n: int = 1, timeout: float = 10.0) -> list[str]:
        deadline = time.monotonic() + timeout
        with self._cond:
            while len(self._inflight) < n:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise Unavailable(f"{n} planner worker(s) on site {self._site}", retry_after_s=2.0)
                self._cond.wait(left)
            return sorted(self._inflight)

    def wait_busy(self, worker: str, timeout: float = 10.0) -> bool:
        """Wait until ``worker`` has a chunk in flight; False if it had none within ``timeout`` s."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._inflight.get(worker, 0) < 1:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def _acquire(self, tried: set[str]) -> tuple[str, zenoh.CancellationToken]:
        deadline = time.monotonic() + self.timeout_s
        with self._cond:
            while not self._inflight:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise Unavailable(f"the planner pool of site {self._site}", retry_after_s=2.0)
                self._cond.wait(left)
            fresh = [w for w in self._inflight if w not in tried] or list(self._inflight)
            worker = min(fresh, key=lambda w: (self._inflight[w], w))
            self._inflight[worker] += 1
            token = zenoh.CancellationToken()
            self._tokens[worker].add(token)
            self._cond.notify_all()  # for wait_busy
            return worker, token

    def _release(self, worker: str, token: zenoh.CancellationToken) -> None:
        with self._cond:
            # a request of a worker that died counts no more, even once a worker of its id is back
            if token in self._tokens.get(worker, ()):
                self._inflight[worker] -= 1
                self._tokens[worker].discard(token)

    def call(
        self,
        op: Op[Req, Rep],
        request: Req,
        *,
        timeout_s: float | None = None,
        attempts: int | None = None,
        since: float | None = None,
    ) -> Rep:
        """One request to the least-loaded worker, re-sent to another when its worker dies or stalls.

        Errors a worker *answers* (bad input, unreachable goals) are raised, not retried; a reply
        that cannot be read, or a worker's answer that it could not read the request's envelope
        (both garbled on the way), are re-sent like a request nobody answered.
        ``timeout_s`` and ``attempts`` default to the pool's (a long job passes its own).
        ``since``: when the request's origin arrived (workers serve the oldest first); default
        that of the request this thread serves (:func:`~services.bus.rpc.origin`).
        """
        payload = encode(request)
        since = since if since is not None else origin()
        tried: set[str] = set()
        for attempt in range(self.attempts if attempts is None else attempts):
            worker, token = self._acquire(tried)
            try:
                key = keys.planner(self._site, worker, op.name)
                wait = self.timeout_s if timeout_s is None else timeout_s
                reply = call_raw(self._session, key, payload, timeout=wait, cancel=token, since=since)
            except Unavailable:
                reply = None
            finally:
                self._release(worker, token)
            if reply is None:
                problem = "did not answer"
            else:
                try:
                    return decode_reply(reply, op.reply, f"planner worker {worker} ({op.name})")
                except BadReply as exc:  # garbled on its way back
                    problem = f"sent a reply that could not be read ({exc.field}: expected {exc.expected})"
                except InvalidInput as exc:
                    if exc.field not in ENVELOPE_FIELDS:
                        raise  # the worker read the request and refused it: another worker would too
                    problem = f"could not read the request ({exc.message})"  # garbled on its way there
            tried.add(worker)
            self.resent += 1
            log.warning("planner %s %s (%s, attempt %d); re-sending", worker, problem, op.name, attempt + 1)
            if self._resent is not None:
                self._resent.inc()
        last = f"; the last, {worker}, {problem}" if tried else ""
        raise Unavailable(f"the planner pool of site {self._site} (tried {sorted(tried)}{last})", retry_after_s=2.0)

    def planner(
        self, spec_id: str, spec_version: int, style: pl.StyleRef | None = None, *, cells_m: float | None = None
    ) -> PoolPlanner:
        """The version's planner on its rules (on a robot type's lattice with ``style``), or with
        ``cells_m`` on the corrections features (thesis 9.1)."""
        ref = pl.SpecRef(spec_id=spec_id, spec_version=spec_version, style=style, cells_m=cells_m)
        return PoolPlanner(self, ref)

    def map_chunks(self, requests: Sequence[pl.PlanBatch]) -> list[pl.PlanBatchReply]:
        if len(requests) == 1:  # one chunk: sent from this thread (a hand-over to the pool costs switches)
            return [self.call(ops.PLAN, requests[0])]
        since = origin()  # the pool's threads serve no request: the chunks carry the caller's origin
        return list(self._executor.map(lambda r: self.call(ops.PLAN, r, since=since), requests))


class PoolPlanner:
    """The session planner port over the pool, bound to one spec version.

    Implements :class:`~shared.planning.protocol.Planner` (batches split into about two chunks
    per live worker, along their larger dimension) and the graph questions a session asks:
    the version's constraints, entropy ratios, path evaluation, snapping corrections and (on the
    corrections features) the cost map.
    """

    def __init__(self, pool: WorkerPool, spec: pl.SpecRef) -> None:
        self.pool, self.spec = pool, spec
        self._constraints: pl.ConstraintsReply | None = None
        self._cost_map: pl.CostMapMsg | None = None

    def constraints(self) -> pl.ConstraintsReply:
        if self._constraints is None:
            self._constraints = self.pool.call(ops.CONSTRAINTS, pl.ConstraintsGet(spec=self.spec))
        return self._constraints

    def cost_map(self) -> pl.CostMapMsg:
        if self._cost_map is None:
            self._cost_map = self.pool.call(ops.COST_MAP, pl.CostMapGet(spec=self.spec))
        return self._cost_map

    @property
    def dim(self) -> int:
        if self.spec.cells_m is not None:
            return self.cost_map().dim
        return len(self.constraints().constraints)

    def plan_batch(self, tasks: Sequence[Task], weights: npt.NDArray[np.float64]) -> list[list[PlanResult]]:
        wm = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        # About two chunks per worker when the pool is idle; fewer when other batches keep the
        # workers busy already (many sessions at once), down to one: splitting then only adds
        # messages, not parallelism.
        n_chunks = max(1, 2 * len(self.pool.workers) - self.pool.in_flight)
        task_list = [TaskMsg.of(t) for t in tasks]

        def req(t: Sequence[TaskMsg], w: npt.NDArray[np.float64]) -> pl.PlanBatch:
            return pl.PlanBatch(spec=self.spec, tasks=list(t), weights=w)

        if wm.shape[0] >= len(task_list):
            parts = [p for p in np.array_split(np.arange(wm.shape[0]), min(n_chunks, wm.shape[0])) if p.size]
            chunks = self.pool.map_chunks([req(task_list, wm[p]) for p in parts])
            return [[r.result() for r in row] for chunk in chunks for row in chunk.results]
        tparts = [p for p in np.array_split(np.arange(len(task_list)), min(n_chunks, len(task_list))) if p.size]
        chunks = self.pool.map_chunks([req([task_list[i] for i in p], wm) for p in tparts])
        return [[r.result() for chunk in chunks for r in chunk.results[k]] for k in range(wm.shape[0])]

    def entropy_ratios(self, weights: npt.NDArray[np.float64]) -> list[float]:
        return self.pool.call(ops.ENTROPY, pl.Entropy(spec=self.spec, weights=np.atleast_2d(weights))).ratios

    def evaluate(
        self, paths: Sequence[PlanResult], weights: npt.NDArray[np.float64] | None = None
    ) -> list[pl.EvaluatedPath]:
        items = [pl.PathEdges(task_id=p.task_id, edges=p.edges) for p in paths]
        return self.pool.call(ops.EVALUATE, pl.Evaluate(spec=self.spec, paths=items, weights=weights)).paths

    def snap(
        self,
        task: Task,
        weights: npt.NDArray[np.float64],
        *,
        via: npt.NDArray[np.float64] | None = None,
        drawn: npt.NDArray[np.float64] | None = None,
        shown: npt.NDArray[np.int64] | None = None,
        edges: npt.NDArray[np.int64] | None = None,
    ) -> PlanResult:
        req = pl.Snap(
            spec=self.spec, task=TaskMsg.of(task), weights=weights, via=via, drawn=drawn, shown=shown, edges=edges
        )
        return self.pool.call(ops.SNAP, req).result.result()
