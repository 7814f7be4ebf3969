"""What origin time a queued query counts with (the order a server serves its queue in), and what
a caller is told when a service does not answer or sends a reply it cannot read."""

from __future__ import annotations

import asyncio
import contextvars
import struct
from dataclasses import dataclass

import pytest
import zenoh

from services.bus import rpc
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import pack
from shared.errors import BadReply, Unavailable


@dataclass
class Attachment:
    data: bytes

    def to_bytes(self) -> bytes:
        return self.data


@dataclass
class Query:
    attachment: Attachment | None


NOW = 1_000_000.0


@pytest.mark.parametrize(
    ("attachment", "expected"),
    [
        (None, NOW),  # no origin: its arrival
        (Attachment(struct.pack("<d", NOW - 2.5)), NOW - 2.5),
        (Attachment(struct.pack("<d", NOW + 30.0)), NOW),  # a clock ahead: no later than now
        (Attachment(struct.pack("<d", NOW - 3600.0)), NOW - rpc.ORIGIN_SLACK_S),  # far behind: the slack
        (Attachment(struct.pack("<d", float("nan"))), NOW),
        (Attachment(b"garbled"), NOW),
    ],
)
def test_a_query_counts_from_its_origin_within_the_slack(attachment: Attachment | None, expected: float) -> None:
    assert rpc._since(Query(attachment), NOW) == expected  # type: ignore[arg-type]


def test_calls_made_in_arrival_order_carry_no_origin_and_the_origin_comes_back_after() -> None:
    def serving() -> tuple[float | None, float | None]:
        rpc._ORIGIN.set(NOW)  # as a server thread does for the request it serves
        with rpc.arrival_order():
            inside = rpc.origin()
        return inside, rpc.origin()

    assert contextvars.copy_context().run(serving) == (None, NOW)


def test_a_service_that_does_not_answer_is_named_by_its_process_and_operation_not_its_key() -> None:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", "[]")
    with zenoh.open(conf) as session:  # alone: nobody serves anything
        client = rpc.BusClient(session, "s1", 0.2, user="gateway")
        with pytest.raises(Unavailable) as err:
            client(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
        assert err.value.message == "spec_store (spec/get) is unavailable; retry in 1 s"
        with pytest.raises(Unavailable, match=r"^the learner \(session/status\) is unavailable"):
            asyncio.run(client.acall(ops.SESSION_STATUS, ln.SessionStatus(session_id="x")))


def test_a_reply_that_cannot_be_read_is_a_bad_reply_naming_the_service_and_operation() -> None:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", "[]")
    reply = pack({"spec_id": "wh"}) + b"\x01"  # a document and a byte after it
    with zenoh.open(conf) as session:
        key = rpc.key_of("s1", ops.SPEC_GET)
        queryable = session.declare_queryable(key, lambda q: q.reply(q.key_expr, reply))
        client = rpc.BusClient(session, "s1", 5.0, user="gateway")
        try:
            with pytest.raises(BadReply) as err:
                client(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
            with pytest.raises(BadReply) as aerr:
                asyncio.run(client.acall(ops.SPEC_GET, st.SpecGet(spec_id="wh")))
        finally:
            queryable.undeclare()  # type: ignore[no-untyped-call]
    expected = (
        "the reply of spec_store (spec/get) could not be read"
        " (payload: expected one msgpack document, got 1 more byte after it); retry in 1 s"
    )
    assert err.value.message == aerr.value.message == expected
