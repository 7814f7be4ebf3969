"""A server's queue through a real router: queued requests are served oldest origin first; calls
from an event loop."""

from __future__ import annotations

import asyncio
import threading
import time

import pytest

from services.bus.rpc import BusClient, Server, call, key_of, origin, routes
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.errors import NotFound, Unavailable
from tests.integration.conftest import SITE, Fleet, wait_for


def test_a_request_carrying_an_older_origin_is_served_before_newer_ones(fleet: Fleet) -> None:
    served: list[float] = []
    release = threading.Event()

    def handler(req: ln.SessionList) -> ln.SessionListReply:
        seen = origin()
        assert seen is not None
        served.append(seen)
        if len(served) == 1:
            release.wait(30)  # hold the only thread while the others queue
        return ln.SessionListReply(sessions=[])

    key = key_of(SITE, ops.SESSION_LIST)
    with (
        fleet.client("learner") as serving,
        Server(serving, routes(SITE, {ops.SESSION_LIST: handler}), name="t", threads=1) as server,
    ):

        def ask(since: float | None = None) -> threading.Thread:
            t = threading.Thread(
                target=lambda: call(fleet.session, key, ops.SESSION_LIST, ln.SessionList(), timeout=30, since=since)
            )
            t.start()
            return t

        first = ask()
        wait_for(lambda: len(served) == 1, 30, "the first request served")
        newer = ask()  # no origin: its arrival counts
        wait_for(lambda: server.queue_depth == 1, 30, "the newer request queued")
        older = time.time() - 5.0
        oldest = ask(since=older)
        wait_for(lambda: server.queue_depth == 2, 30, "both requests queued")
        release.set()
        for t in (first, newer, oldest):
            t.join(30)
    assert len(served) == 3
    assert abs(served[1] - older) < 1e-6  # the older origin overtook the request queued before it
    assert served[2] > served[0] > served[1]


def test_a_call_from_an_event_loop_gets_the_reply_the_error_or_unavailable(fleet: Fleet) -> None:
    failing = threading.Event()

    def handler(req: ln.SessionList) -> ln.SessionListReply:
        if failing.is_set():
            raise NotFound("learning session", "missing")
        return ln.SessionListReply(sessions=[])

    client = fleet.call()
    with (
        fleet.client("learner") as serving,
        Server(serving, routes(SITE, {ops.SESSION_LIST: handler}), name="t", threads=1),
    ):
        wait_for(lambda: _served(client), 30, "the test's server reachable")
        assert asyncio.run(client.acall(ops.SESSION_LIST, ln.SessionList())) == ln.SessionListReply(sessions=[])
        failing.set()
        with pytest.raises(NotFound, match="missing"):
            asyncio.run(client.acall(ops.SESSION_LIST, ln.SessionList()))
    with pytest.raises(Unavailable):  # nobody serves it any more
        asyncio.run(client.acall(ops.SESSION_LIST, ln.SessionList(), timeout=0.5))


def _served(client: BusClient) -> bool:
    try:
        asyncio.run(client.acall(ops.SESSION_LIST, ln.SessionList(), timeout=1.0))
    except Unavailable:
        return False
    return True
