"""Request/reply over Zenoh queryables.

A :class:`Server` declares one queryable per operation. Its Zenoh callback never blocks: it
hands the query to a worker thread, which decodes, calls the handler (core code), encodes and
replies. Every exception becomes an error reply (``reply_err``) and the server keeps serving.
:func:`call` sends one request and waits at most ``timeout`` seconds; it checks every reply.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Mapping
from types import TracebackType
from typing import Any

import zenoh

from services.metrics import RequestMetrics
from shared.errors import Unavailable
from shared.wire import RemoteError, decode, encode, error_body, raise_for

log = logging.getLogger(__name__)
Handler = Callable[[bytes | None], bytes]


class Server:
    """Serve ``handlers`` (key -> function of the request payload) with ``threads`` workers."""

    def __init__(
        self,
        session: zenoh.Session,
        handlers: Mapping[str, Handler],
        *,
        name: str,
        threads: int = 2,
        metrics: RequestMetrics | None = None,
    ) -> None:
        self._session = session
        self._handlers = dict(handlers)
        # metrics label: the last two key segments (e.g. "map/put", "w1/plan"), computed once per key
        self._ops = {key: "/".join(key.rsplit("/", 2)[-2:]) for key in self._handlers}
        self._name = name
        self._queue: queue.Queue[tuple[str, zenoh.Query] | None] = queue.Queue()
        self._threads = [threading.Thread(target=self._work, name=f"{name}-{i}", daemon=True) for i in range(threads)]
        self._queryables: list[zenoh.Queryable[None]] = []
        self._metrics = metrics

    @property
    def queue_depth(self) -> int:
        return self._queue.qsize()

    def __enter__(self) -> Server:
        for t in self._threads:
            t.start()
        for key in self._handlers:
            self._queryables.append(self._session.declare_queryable(key, self._enqueue(key)))
        return self

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        for q in reversed(self._queryables):
            q.undeclare()  # type: ignore[no-untyped-call]
        self._queryables.clear()
        for _ in self._threads:
            self._queue.put(None)
        for t in self._threads:
            t.join(timeout=5)

    def _enqueue(self, key: str) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            self._queue.put((key, query))
            if self._metrics is not None:
                self._metrics.set_queue_depth(self._queue.qsize())

        return on_query

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            key, query = item
            del item  # the query's final reply goes out when its last reference is dropped
            op = self._ops[key]
            started = time.perf_counter()
            outcome = "ok"
            try:
                payload = query.payload.to_bytes() if query.payload is not None else None
                query.reply(query.key_expr, self._handlers[key](payload))
            except Exception as exc:  # every failure becomes an error reply; the server goes on
                outcome = getattr(exc, "code", "internal")
                if outcome == "internal":
                    log.exception("%s: %s failed", self._name, key)
                try:
                    query.reply_err(encode(error_body(exc)))
                except Exception:  # the querier is gone; nothing left to tell it
                    log.warning("%s: could not send the error reply for %s", self._name, key)
            finally:
                del query
                if self._metrics is not None:
                    self._metrics.observe(op, outcome, time.perf_counter() - started)
                    self._metrics.set_queue_depth(self._queue.qsize())


def call(
    session: zenoh.Session, key: str, payload: bytes, *, timeout: float, cancel: zenoh.CancellationToken | None = None
) -> bytes:
    """One request; returns the first OK reply's payload.

    An error reply is returned as it is (the caller decodes it to a typed error); no reply
    within ``timeout`` seconds raises :class:`Unavailable`.
    """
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


def request(session: zenoh.Session, key: str, body: Mapping[str, Any], *, timeout: float) -> dict[str, Any]:
    """Encode ``body``, call ``key``, decode the reply (error replies raise typed errors)."""
    try:
        return decode(call(session, key, encode(body), timeout=timeout))
    except RemoteError as exc:
        if exc.code == "unavailable":
            raise Unavailable(key) from exc
        raise_for(exc.code, exc.message, exc.field)
        raise
