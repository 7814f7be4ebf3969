"""Typed request/reply over Zenoh queryables: one generic route and one generic call.

A :class:`Server` declares one queryable per :class:`Route`. Its Zenoh callback never blocks:
it hands the query to a worker thread, which decodes the request as the operation's request
type, calls the handler (core code), encodes the reply and answers. Reads may have threads of
their own (``read_threads``), so that a read never waits behind long writes. Every exception becomes
an error reply (``reply_err``, the error envelope of :mod:`shared.contracts.base`) and the
server keeps serving. :func:`call` sends one typed request and waits at most ``timeout``
seconds; an error reply is raised again as the error the server raised.

Queued requests are served oldest first, and a request made while serving another is as old as
that one: its query carries the time its origin arrived (an attachment, :func:`origin`). A
learner answer that needs three rounds of plans on the planner workers thus gets its second and
third rounds ahead of the first rounds of answers that came after it, so answers finish about
in the order they came, instead of each round queueing behind all newer work (the answers
needing more rounds would otherwise wait several times as long as the others). Long operations
may opt out (:func:`arrival_order`): the learner's session creations do, so that a burst of
them does not go ahead of every answer sent meanwhile.
"""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
import itertools
import logging
import math
import queue
import struct
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Generic

import zenoh

from services.metrics import RequestMetrics
from shared import keys
from shared.contracts.base import Contract, decode, decode_reply, encode, encode_error
from shared.contracts.ops import Op, Rep, Req
from shared.errors import InvalidInput, Unavailable

log = logging.getLogger(__name__)

_ORIGIN: contextvars.ContextVar[float | None] = contextvars.ContextVar("prefleet_rpc_origin", default=None)
ORIGIN_SLACK_S = 60.0
"""An origin time older than this (another host's clock far behind) counts as this old, so a
skewed clock can put its requests first but never keep other requests waiting indefinitely."""
LEARNER_TIMEOUT_S = 120.0
"""How long a caller waits for a learner operation: one may plan on many workers (several chunks)."""
SERVICE_NAMES = {"store": "spec_store", "learner": "the learner", "planner": "a planner worker"}
"""How an error names a service that does not answer (``Op.service`` to the process's name)."""


def origin() -> float | None:
    """When the request this thread is serving arrived (wall-clock seconds), None outside one."""
    return _ORIGIN.get()


@contextlib.contextmanager
def arrival_order() -> Iterator[None]:
    """Within it, calls carry no origin: the servers they reach queue them by their arrival, as
    a request of no one's (for long operations that should not go ahead of shorter ones)."""
    token = _ORIGIN.set(None)
    try:
        yield
    finally:
        _ORIGIN.reset(token)


def _attachment(since: float | None) -> bytes | None:
    return None if since is None else struct.pack("<d", since)


def _since(query: zenoh.Query, now: float) -> float:
    """The origin time a query carries (its arrival if none or garbled), at most the slack old."""
    raw = query.attachment
    if raw is not None:
        data = raw.to_bytes()
        if len(data) == 8:
            t = float(struct.unpack("<d", data)[0])
            if math.isfinite(t):
                return min(now, max(now - ORIGIN_SLACK_S, t))
    return now


@dataclass(frozen=True)
class Route(Generic[Req, Rep]):
    """Serve ``op`` on ``key`` with ``handler``.

    An operation with a subject (:attr:`Op.subject`) is served on every subject (``.../by/*``
    or ``.../*``), and its handler gets the subject of each query's key as a second argument:
    for a write, the bus user the router authenticated as its caller.
    """

    key: str
    op: Op[Req, Rep]
    handler: Callable[..., Rep]

    def __call__(self, payload: bytes | None, key: str | None = None) -> bytes:
        request = decode(payload, self.op.request)
        if self.op.subject is not None:
            subject = keys.check_id(self.op.subject, keys.last_segment(key or ""))
            reply = self.handler(request, subject)
        else:
            reply = self.handler(request)
        if not isinstance(reply, self.op.reply):
            raise TypeError(f"{self.op.name} handler returned {type(reply).__name__}, not {self.op.reply.__name__}")
        return encode(reply)


def routes(
    site: str, handlers: dict[Op[Any, Any], Callable[..., Contract]], worker: str | None = None
) -> list[Route[Any, Any]]:
    """Routes for a service's handlers, keyed as :mod:`shared.keys` says for the op's service."""
    out: list[Route[Any, Any]] = []
    for op, fn in handlers.items():
        out.append(Route(key_of(site, op, worker, keys.ANY if op.subject else None), op, fn))
    return out


def key_of(site: str, op: Op[Any, Any], worker: str | None = None, subject: str | None = None) -> str:
    """The key of ``op``; ``subject``: the caller of a write, the id of a keyed read (``ANY`` to serve)."""
    if op.service == "store":
        return keys.store(site, op.name, subject)
    if op.service == "learner":
        return keys.learner(site, op.name, subject)
    if worker is None:
        raise InvalidInput("worker", "a planner worker id for planner operations")
    return keys.planner(site, worker, op.name)


_Item = tuple[float, int, "Route[Any, Any] | None", "zenoh.Query | None"]


class Server:
    """Serve ``routes`` with ``threads`` worker threads, the oldest queued request first."""

    def __init__(
        self,
        session: zenoh.Session,
        routes: Sequence[Route[Any, Any]],
        *,
        name: str,
        threads: int = 2,
        read_threads: int = 0,
        metrics: RequestMetrics | None = None,
    ) -> None:
        self._session = session
        self._routes = {r.key: r for r in routes}
        self._name = name
        self._queue: queue.PriorityQueue[_Item] = queue.PriorityQueue()
        self._reads: queue.PriorityQueue[_Item] = queue.PriorityQueue() if read_threads > 0 else self._queue
        self._seq = itertools.count()  # ties (same origin) in arrival order
        lanes = [(self._queue, f"{name}-{i}") for i in range(threads)]
        lanes += [(self._reads, f"{name}-read-{i}") for i in range(read_threads)]
        self._threads = [threading.Thread(target=self._work, args=(q,), name=n, daemon=True) for q, n in lanes]
        self._queryables: list[zenoh.Queryable[None]] = []
        self._metrics = metrics

    @property
    def queue_depth(self) -> int:
        return self._queue.qsize() + (self._reads.qsize() if self._reads is not self._queue else 0)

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
        for t in self._threads:
            (self._reads if "-read-" in t.name else self._queue).put((float("inf"), next(self._seq), None, None))
        for t in self._threads:
            t.join(timeout=5)

    def _enqueue(self, r: Route[Any, Any]) -> Callable[[zenoh.Query], None]:
        lane = self._queue if r.op.writes else self._reads

        def on_query(query: zenoh.Query) -> None:
            lane.put((_since(query, time.time()), next(self._seq), r, query))
            if self._metrics is not None:
                self._metrics.set_queue_depth(self.queue_depth)

        return on_query

    def _work(self, lane: queue.PriorityQueue[_Item]) -> None:
        while True:
            since, _, r, query = lane.get()
            if r is None or query is None:
                return
            _ORIGIN.set(since)  # calls made while serving it carry its origin
            started = time.perf_counter()
            outcome = "ok"
            try:
                payload = query.payload.to_bytes() if query.payload is not None else None
                query.reply(query.key_expr, r(payload, str(query.key_expr)))
            except Exception as exc:  # every failure becomes an error reply; the server goes on
                outcome = getattr(exc, "code", "internal")
                if outcome == "internal":
                    log.exception("%s: %s failed", self._name, r.op.name)
                try:
                    query.reply_err(encode_error(exc))
                except Exception:  # the querier is gone; nothing left to tell it
                    log.warning("%s: could not send the error reply for %s", self._name, r.op.name)
            finally:
                del query  # the query's final reply goes out when its last reference is dropped
                _ORIGIN.set(None)
                if self._metrics is not None:
                    self._metrics.observe(r.op.name, outcome, time.perf_counter() - started)
                    self._metrics.set_queue_depth(self.queue_depth)


def call_raw(
    session: zenoh.Session,
    key: str,
    payload: bytes,
    *,
    timeout: float,
    cancel: zenoh.CancellationToken | None = None,
    since: float | None = None,
) -> bytes:
    """One request; the first reply's payload (OK or error), :class:`Unavailable` if none comes.

    ``since``: the origin time the request carries (default: that of the request this thread
    serves, :func:`origin`; none outside one, and the server takes its arrival)."""
    # Zenoh's own channel: the replies wait in it, and this thread waits for them with the GIL
    # released (no Python callback on Zenoh's threads, no queue handing a reply over). The query
    # ends, and the channel closes, at its timeout, its cancellation or its last reply.
    replies = session.get(
        key,
        payload=payload,
        timeout=timeout,
        cancellation_token=cancel,
        attachment=_attachment(since if since is not None else origin()),
    )
    try:
        for reply in replies:
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
            if reply.err is not None:
                return reply.err.payload.to_bytes()
    except zenoh.ZError:
        pass
    raise Unavailable(key)


async def acall_raw(session: zenoh.Session, key: str, payload: bytes, *, timeout: float) -> bytes:
    """:func:`call_raw` for an event loop: the reply resolves a future (Zenoh's callback thread
    hands it over), so no thread waits for it; the request carries no origin (it starts one)."""
    loop = asyncio.get_running_loop()
    reply: asyncio.Future[bytes] = loop.create_future()

    def settle(payload_: bytes | None) -> None:
        if not reply.done():
            if payload_ is None:
                reply.set_exception(Unavailable(key))
            else:
                reply.set_result(payload_)

    def hand_over(payload_: bytes | None) -> None:
        with contextlib.suppress(RuntimeError):  # the loop closed meanwhile: nobody waits any more
            loop.call_soon_threadsafe(settle, payload_)

    def on_reply(r: zenoh.Reply) -> None:
        got = r.ok if r.ok is not None else r.err
        if got is not None:
            hand_over(got.payload.to_bytes())

    session.get(
        key,
        zenoh.handlers.Callback(on_reply, lambda: hand_over(None)),
        payload=payload,
        timeout=timeout,
    )
    try:
        return await asyncio.wait_for(reply, timeout + 1.0)
    except TimeoutError:
        raise Unavailable(key) from None


def call(
    session: zenoh.Session,
    key: str,
    op: Op[Req, Rep],
    request: Req,
    *,
    timeout: float,
    cancel: zenoh.CancellationToken | None = None,
    since: float | None = None,
) -> Rep:
    """A typed request to ``key``; an error reply raises the error the server raised, a reply
    that cannot be read :class:`~shared.errors.BadReply` (an :class:`Unavailable`: retry)."""
    try:
        raw = call_raw(session, key, encode(request), timeout=timeout, cancel=cancel, since=since)
    except Unavailable:
        raise unavailable(op) from None
    return decode_reply(raw, op.reply, described(op))


def described(op: Op[Any, Any]) -> str:
    """The service and operation of ``op`` as errors name them: ``spec_store (spec/get)``."""
    return f"{SERVICE_NAMES[op.service]} ({op.name})"


def unavailable(op: Op[Any, Any]) -> Unavailable:
    """What a caller is told when ``op``'s service does not answer: the service and the operation,
    not the bus key (``spec_store (spec/get) is unavailable; retry in 1 s``)."""
    return Unavailable(described(op))


def author_of(named: str, caller: str) -> str:
    """Who wrote something: ``<named> via <caller>``, the caller being the bus user the router
    authenticated (a write's key names it, :mod:`shared.keys`), ``named`` whom that service
    speaks for (the gateway's human, from the token); the caller alone when it names nobody else."""
    return f"{named} via {caller}" if named and named != caller else caller


class BusClient:
    """Calls to spec_store and the learner of one site as bus user ``user``, with the process's
    default timeout. Writes go to the keys of ``user`` (the only ones the router lets it call)."""

    def __init__(self, session: zenoh.Session, site: str, timeout_s: float, *, user: str) -> None:
        self.session, self.site, self.timeout_s, self.user = session, site, timeout_s, keys.check_id("user", user)

    def __call__(
        self, op: Op[Req, Rep], request: Req, *, timeout: float | None = None, subject: str | None = None
    ) -> Rep:
        """One call; ``subject``: the id of a keyed read (a write's is always this client's user)."""
        key = key_of(self.site, op, subject=self.user if op.writes else subject)
        return call(self.session, key, op, request, timeout=timeout or self.timeout_s)

    async def acall(self, op: Op[Req, Rep], request: Req, *, timeout: float | None = None) -> Rep:
        """One call from an event loop (:func:`acall_raw`); keyed reads are not needed there."""
        key = key_of(self.site, op, subject=self.user if op.writes else None)
        try:
            raw = await acall_raw(self.session, key, encode(request), timeout=timeout or self.timeout_s)
        except Unavailable:
            raise unavailable(op) from None
        return decode_reply(raw, op.reply, described(op))
