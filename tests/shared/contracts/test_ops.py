"""Every bus operation and event through encode and decode, and garbled payloads.

Each request, reply and event type has an example (``examples.py``) built from real values (a
path planned on the thesis' Fig. 4.3 graph, the bundled lattice settings). Round trips must give
back equal messages; every garbled payload must give one :class:`InvalidInput` naming the field,
never another exception. The error envelope and array fields are tested in ``test_base.py``.
"""

from __future__ import annotations

from typing import Any

import msgpack
import pytest

from shared.contracts.base import Contract, decode, encode, pack, unpack
from shared.contracts.ops import EVENTS, OPS
from shared.errors import InvalidInput
from tests.shared.contracts.examples import examples

EXAMPLES = examples()
TYPES = sorted({t for op in OPS for t in (op.request, op.reply)} | set(EVENTS.values()), key=lambda t: t.__name__)


def same(a: Contract, b: Contract) -> bool:
    return bool(a.model_dump_json() == b.model_dump_json())


def test_every_operation_and_event_type_has_an_example() -> None:
    assert set(TYPES) <= set(EXAMPLES), sorted(t.__name__ for t in set(TYPES) - set(EXAMPLES))


@pytest.mark.parametrize("model", TYPES, ids=lambda t: t.__name__)
def test_round_trip_through_msgpack(model: type[Contract]) -> None:
    msg = EXAMPLES[model]
    data = encode(msg)
    assert msgpack.unpackb(data)["v"] == 1
    assert same(decode(data, model), msg)


@pytest.mark.parametrize("model", TYPES, ids=lambda t: t.__name__)
def test_garbled_payloads_are_one_invalid_input(model: type[Contract]) -> None:
    good = encode(EXAMPLES[model])
    garbled: list[bytes | None] = [None, b"", b"\xc1", b"\x93\x01\x02\x03", pack({"v": 2}), good[: len(good) // 2]]
    garbled.append(msgpack.packb({"v": 1, **{"no_such_field": 1}}))
    for payload in garbled:
        with pytest.raises(InvalidInput) as err:
            decode(payload, model)
        assert err.value.field and err.value.expected, payload
    doc = unpack(good)
    for name, value in doc.items():  # every field with a value of the wrong kind is refused by name
        wrong: Any = {"nested": 1} if not isinstance(value, dict) else 7
        with pytest.raises(InvalidInput) as err:
            decode(pack({**doc, name: wrong}), model)
        assert err.value.field is not None and err.value.field.split(".")[0].split("[")[0] == name
