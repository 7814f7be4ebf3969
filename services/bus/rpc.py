"""Typed request/reply over Zenoh queryables: one generic route and one generic call.

A :class:`Server` declares one queryable per :class:`Route`. Its Zenoh callback never blocks:
it hands the query to a worker thread, which decodes the request as the operation's request
type, calls the handler (core code), encodes the reply and answers. Every exception becomes
an error reply (``reply_err``, the error envelope of :mod:`shared.contracts.base`) and the
server keeps serving. :func:`call` sends one typed request and waits at most ``timeout``
seconds; an error reply is raised again as the error the server raised.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Generic

import zenoh

from services.metrics import RequestMetrics
from shared import keys
from shared.contracts.base import Contract, decode, encode, encode_error
from shared.contracts.ops import Op, Rep, Req
from shared.errors import InvalidInput, Unavailable

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Route(Generic[Req, Rep]):
    """Serve ``op`` on ``key`` with ``handler``."""

    key: str
    op: Op[Req, Rep]
    handler: Callable[[Req], Rep]

    def __call__(self, payload: bytes | None) -> bytes:
        request = decode(payload, self.op.request)
        reply = self.handler(request)
        if not isinstance(reply, self.op.reply):
            raise TypeError(f"{self.op.name} handler returned {type(reply).__name__}, not {self.op.reply.__name__}")
        return encode(reply)


def routes(
    site: str, handlers: dict[Op[Any, Any], Callable[[Any], Contract]], worker: str | None = None
) -> list[Route[Any, Any]]:
    """Routes for a service's handlers, keyed as :mod:`shared.keys` says for the op's service."""
    out: list[Route[Any, Any]] = []
    for op, fn in handlers.items():
        out.append(Route(key_of(site, op, worker), op, fn))
    return out


def key_of(site: str, op: Op[Any, Any], worker: str | None = None) -> str:
    if op.service == "store":
        return keys.store(site, op.name)
    if op.service == "learner":
        return keys.learner(site, op.name)
    if worker is None:
        raise InvalidInput("worker", "a planner worker id for planner operations")
    return keys.planner(site, worker, op.name)


class Server:
    """Serve ``routes`` with ``threads`` worker threads."""

    def __init__(
        self,
        session: zenoh.Session,
        routes: Sequence[Route[Any, Any]],
        *,
        name: str,
        threads: int = 2,
        metrics: RequestMetrics | None = None,
    ) -> None:
        self._session = session
        self._routes = {r.key: r for r in routes}
        self._name = name
        self._queue: queue.Queue[tuple[Route[Any, Any], zenoh.Query] | None] = queue.Queue()
        self._threads = [threading.Thread(target=self._work, name=f"{name}-{i}", daemon=True) for i in range(threads)]
        self._queryables: list[zenoh.Queryable[None]] = []
        self._metrics = metrics

    @property
    def queue_depth(self) -> int:
        return self._queue.qsize()

    def __enter__(self) -> Server:
        for t in self._threads:
            t.start()
        for key, r in self._routes.items():
            self._queryables.append(self._session.declare_queryable(key, self._enqueue(r)))
        return self

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        for q in reversed(self._queryables):
            q.undeclare()  # type: ignore[no-untyped-call]
        self._queryables.clear()
        for _ in self._threads:
            self._queue.put(None)
        for t in self._threads:
            t.join(timeout=5)

    def _enqueue(self, r: Route[Any, Any]) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            self._queue.put((r, query))
            if self._metrics is not None:
                self._metrics.set_queue_depth(self._queue.qsize())

        return on_query

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            r, query = item
            del item  # the query's final reply goes out when its last reference is dropped
            started = time.perf_counter()
            outcome = "ok"
            try:
                payload = query.payload.to_bytes() if query.payload is not None else None
                query.reply(query.key_expr, r(payload))
            except Exception as exc:  # every failure becomes an error reply; the server goes on
                outcome = getattr(exc, "code", "internal")
                if outcome == "internal":
                    log.exception("%s: %s failed", self._name, r.op.name)
                try:
                    query.reply_err(encode_error(exc))
                except Exception:  # the querier is gone; nothing left to tell it
                    log.warning("%s: could not send the error reply for %s", self._name, r.op.name)
            finally:
                del query
                if self._metrics is not None:
                    self._metrics.observe(r.op.name, outcome, time.perf_counter() - started)
                    self._metrics.set_queue_depth(self._queue.qsize())


def call_raw(
    session: zenoh.Session, key: str, payload: bytes, *, timeout: float, cancel: zenoh.CancellationToken | None = None
) -> bytes:
    """One request; the first reply's payload (OK or error), :class:`Unavailable` if none comes."""
    replies: queue.Queue[zenoh.Reply | None] = queue.Queue()
    session.get(
        key,
        zenoh.handlers.Callback(replies.put, lambda: replies.put(None)),
        payload=payload,
        timeout=timeout,
        cancellation_token=cancel,
    )
    deadline = time.monotonic() + timeout + 1.0
    while True:
        try:
            reply = replies.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            raise Unavailable(key) from None
        if reply is None:
            raise Unavailable(key)
        if reply.ok is not None:
            return reply.ok.payload.to_bytes()
        if reply.err is not None:
            return reply.err.payload.to_bytes()


def call(
    session: zenoh.Session,
    key: str,
    op: Op[Req, Rep],
    request: Req,
    *,
    timeout: float,
    cancel: zenoh.CancellationToken | None = None,
) -> Rep:
    """A typed request to ``key``; an error reply raises the error the server raised."""
    return decode(call_raw(session, key, encode(request), timeout=timeout, cancel=cancel), op.reply)


class BusClient:
    """Calls to spec_store and the learner of one site, with the process's default timeout."""

    def __init__(self, session: zenoh.Session, site: str, timeout_s: float) -> None:
        self.session, self.site, self.timeout_s = session, site, timeout_s

    def __call__(self, op: Op[Req, Rep], request: Req, *, timeout: float | None = None) -> Rep:
        return call(self.session, key_of(self.site, op), op, request, timeout=timeout or self.timeout_s)
