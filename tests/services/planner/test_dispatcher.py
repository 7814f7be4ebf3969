"""The worker pool against planner workers on a real Zenoh bus (two peer sessions on loopback):
replies that cannot be read are re-sent, never raised as a decoding exception, and a request of a
worker that died does not count against a worker started again under its id."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import pytest
import zenoh

from services.planner.dispatcher import WorkerPool
from shared import keys
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts.base import encode, encode_error, pack
from shared.errors import InvalidInput, PlanningError, Unavailable
from tests.ports import free_port

SITE = "s1"
REQUEST = pl.Entropy(spec=pl.SpecRef(spec_id="wh", spec_version=1), weights=np.ones((1, 2)))
GOOD = encode(pl.EntropyReply(ratios=[1.0, 1.5]))
TRAILING = GOOD + pack({"ratios": [9.0]})  # one whole reply and a second document after it


class ErrorReply(bytes):
    """A payload a fake worker sends as an error reply (``reply_err``)."""


Answer = Callable[[int], bytes]  # the payload of the n-th query a fake worker gets (1-based)


def peer(listen: str | None = None, connect: str | None = None) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", f'["{listen}"]' if listen else "[]")
    conf.insert_json5("connect/endpoints", f'["{connect}"]' if connect else "[]")
    return zenoh.open(conf)


@pytest.fixture
def bus() -> Iterator[tuple[zenoh.Session, zenoh.Session]]:
    """The pool's session and the fake workers' session, connected over loopback TCP."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with peer(listen=endpoint) as workers, peer(connect=endpoint) as pool_side:
        yield pool_side, workers


@contextmanager
def fake_worker(session: zenoh.Session, worker: str, answer: Answer) -> Iterator[list[int]]:
    """A worker that answers its n-th entropy query with ``answer(n)`` (an error reply if that is an
    :class:`ErrorReply`); yields the count of queries it got."""
    got = [0]

    def on_query(query: zenoh.Query) -> None:
        got[0] += 1
        payload = answer(got[0])
        if isinstance(payload, ErrorReply):
            query.reply_err(payload)
        else:
            query.reply(query.key_expr, payload)

    queryable = session.declare_queryable(keys.planner(SITE, worker, ops.ENTROPY.name), on_query)
    token = session.liveliness().declare_token(keys.alive(SITE, "planner", worker))
    try:
        yield got
    finally:
        token.undeclare()  # type: ignore[no-untyped-call]
        queryable.undeclare()  # type: ignore[no-untyped-call]


def test_a_reply_with_bytes_after_its_document_is_sent_again_and_the_retry_answers(
    bus: tuple[zenoh.Session, zenoh.Session],
) -> None:
    pool_side, workers = bus
    with (
        fake_worker(workers, "w1", lambda n: TRAILING if n == 1 else GOOD) as got,
        WorkerPool(pool_side, SITE, timeout_s=5) as pool,
    ):
        pool.wait_for_workers(1)
        assert pool.call(ops.ENTROPY, REQUEST).ratios == [1.0, 1.5]
        assert (got[0], pool.resent, pool.in_flight) == (2, 1, 0)


def test_a_worker_whose_replies_cannot_be_read_makes_the_pool_unavailable_naming_what_was_wrong(
    bus: tuple[zenoh.Session, zenoh.Session],
) -> None:
    pool_side, workers = bus
    with (
        fake_worker(workers, "w1", lambda n: TRAILING) as got,
        WorkerPool(pool_side, SITE, timeout_s=5, attempts=3) as pool,
    ):
        pool.wait_for_workers(1)
        with pytest.raises(Unavailable) as err:
            pool.call(ops.ENTROPY, REQUEST)
        assert got[0] == 3
        assert err.value.message == (
            "the planner pool of site s1 (tried ['w1']; the last, w1, sent a reply that could not be read"
            " (payload: expected one msgpack document)) is unavailable; retry in 2 s"
        )


def test_a_worker_that_could_not_read_the_request_gets_it_again_but_a_refusal_is_not_resent(
    bus: tuple[zenoh.Session, zenoh.Session],
) -> None:
    pool_side, workers = bus
    garbled = ErrorReply(encode_error(InvalidInput("payload", "one msgpack document", "3 more bytes after it")))
    refused = ErrorReply(encode_error(PlanningError("goal unreachable")))
    with (
        fake_worker(workers, "w1", lambda n: garbled if n == 1 else refused) as got,
        WorkerPool(pool_side, SITE, timeout_s=5) as pool,
    ):
        pool.wait_for_workers(1)
        with pytest.raises(PlanningError, match=r"^goal unreachable$"):
            pool.call(ops.ENTROPY, REQUEST)
        assert (got[0], pool.resent) == (2, 1)


def test_a_request_of_a_dead_worker_does_not_count_against_the_worker_back_under_its_id(
    bus: tuple[zenoh.Session, zenoh.Session],
) -> None:
    pool_side, workers = bus
    with WorkerPool(pool_side, SITE, timeout_s=5) as pool:
        with fake_worker(workers, "w1", lambda n: GOOD):
            pool.wait_for_workers(1)
            worker, token = pool._acquire(set())  # a request sent to w1 that is still in flight...
            assert pool.in_flight == 1
        with pool._cond:  # ...when w1's token goes (w1 died)
            assert pool._cond.wait_for(lambda: not pool._inflight, timeout=10)
        with fake_worker(workers, "w1", lambda n: GOOD):  # and w1 is back before the request returns
            pool.wait_for_workers(1)
            pool._release(worker, token)  # the dead worker's request returns only now
            assert pool.in_flight == 0  # it said -1: w1 looked idler than it was
            assert pool.call(ops.ENTROPY, REQUEST).ratios == [1.0, 1.5]
            assert pool.in_flight == 0
