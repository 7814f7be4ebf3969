"""What origin time a queued query counts with (the order a server serves its queue in)."""

from __future__ import annotations

import contextvars
import struct
from dataclasses import dataclass

import pytest

from services.bus import rpc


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
