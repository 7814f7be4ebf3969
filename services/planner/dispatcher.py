"""The worker pool as a :class:`~shared.planning.protocol.Planner`, for learner and gateway.

Workers are discovered by their liveliness tokens (history on, so workers that were up
before the pool are seen too). A batch is split along its larger dimension into about two
chunks per live worker; each chunk goes to the worker with the fewest chunks in flight. When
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

from services.bus.rpc import call
from shared import keys
from shared.errors import Unavailable
from shared.planning.task import PlanResult, Task
from shared.wire import PlanRequest, RemoteError, plan_reply_from_wire, raise_for

log = logging.getLogger(__name__)


def _cancel_all(tokens: set[zenoh.CancellationToken]) -> None:
    for t in tokens:
        t.cancel()  # type: ignore[no-untyped-call]


class WorkerPool:
    """Live planner workers of a site and the requests in flight to each."""

    def __init__(
        self,
        session: zenoh.Session,
        site: str,
        *,
        timeout_s: float = 60.0,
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

    def wait_for_workers(self, n: int = 1, timeout: float = 10.0) -> list[str]:
        deadline = time.monotonic() + timeout
        with self._cond:
            while len(self._inflight) < n:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise Unavailable(f"{n} planner worker(s) on site {self._site}", retry_after_s=2.0)
                self._cond.wait(left)
            return sorted(self._inflight)

    def _acquire(self, tried: set[str]) -> tuple[str, zenoh.CancellationToken]:
        deadline = time.monotonic() + self.timeout_s
        with self._cond:
            while not self._inflight:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise Unavailable(f"planner workers on site {self._site}", retry_after_s=2.0)
                self._cond.wait(left)
            fresh = [w for w in self._inflight if w not in tried] or list(self._inflight)
            worker = min(fresh, key=lambda w: (self._inflight[w], w))
            self._inflight[worker] += 1
            token = zenoh.CancellationToken()
            self._tokens[worker].add(token)
            return worker, token

    def _release(self, worker: str, token: zenoh.CancellationToken) -> None:
        with self._cond:
            if worker in self._inflight:
                self._inflight[worker] -= 1
                self._tokens[worker].discard(token)

    def send(self, request: PlanRequest) -> list[list[PlanResult]]:
        """One chunk, re-sent to another worker when its worker dies or does not answer."""
        payload = request.to_wire()
        tried: set[str] = set()
        for attempt in range(self.attempts):
            worker, token = self._acquire(tried)
            try:
                reply = call(
                    self._session, keys.planner_plan(self._site, worker), payload, timeout=self.timeout_s, cancel=token
                )
            except Unavailable:
                tried.add(worker)
                self.resent += 1
                log.warning("planner %s did not answer (attempt %d); re-sending", worker, attempt + 1)
                if self._resent is not None:
                    self._resent.inc()
                continue
            finally:
                self._release(worker, token)
            try:
                return plan_reply_from_wire(reply)
            except RemoteError as exc:
                raise_for(exc.code, exc.message, exc.field)
                raise
        raise Unavailable(f"planner workers on site {self._site} (tried {sorted(tried)})", retry_after_s=2.0)

    def planner(self, *, map_hash: str, spec_id: str, spec_version: int, dim: int) -> PoolPlanner:
        return PoolPlanner(self, map_hash=map_hash, spec_id=spec_id, spec_version=spec_version, dim=dim)

    def map_chunks(self, requests: Sequence[PlanRequest]) -> list[list[list[PlanResult]]]:
        return list(self._executor.map(self.send, requests))


class PoolPlanner:
    """The :class:`Planner` protocol over the pool, bound to one (map, spec version)."""

    def __init__(self, pool: WorkerPool, *, map_hash: str, spec_id: str, spec_version: int, dim: int) -> None:
        self.pool = pool
        self.map_hash, self.spec_id, self.spec_version = map_hash, spec_id, spec_version
        self._dim = dim

    @property
    def dim(self) -> int:
        return self._dim

    def plan_batch(self, tasks: Sequence[Task], weights: npt.NDArray[np.float64]) -> list[list[PlanResult]]:
        wm = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        n_chunks = max(1, 2 * len(self.pool.workers))
        task_list = list(tasks)

        def req(t: Sequence[Task], w: npt.NDArray[np.float64]) -> PlanRequest:
            return PlanRequest(self.map_hash, self.spec_id, self.spec_version, tuple(t), w)

        if wm.shape[0] >= len(task_list):
            parts = [p for p in np.array_split(np.arange(wm.shape[0]), min(n_chunks, wm.shape[0])) if p.size]
            chunks = self.pool.map_chunks([req(task_list, wm[p]) for p in parts])
            return [row for chunk in chunks for row in chunk]
        tparts = [p for p in np.array_split(np.arange(len(task_list)), min(n_chunks, len(task_list))) if p.size]
        chunks = self.pool.map_chunks([req([task_list[i] for i in p], wm) for p in tparts])
        return [[r for chunk in chunks for r in chunk[k]] for k in range(wm.shape[0])]
