"""The bus format's envelope, error envelope and array fields.

An error reply must come back as the error the server raised (an unexpected one as an internal
error without its details), a value quoted in an error is cut short, and an array field refuses
NaN and minus infinity by its name while an empty list is an empty array of the field's rank.
A payload that is not one msgpack document is one error saying so; a reply that cannot be read
names who sent it and is an :class:`Unavailable` (the caller may send its request again).
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from shared.contracts import planner as pl
from shared.contracts.base import decode, decode_reply, encode, encode_error, pack, unpack
from shared.contracts.common import TaskMsg
from shared.errors import BadReply, Conflict, FormatError, InvalidInput, NotFound, PlanningError, Unavailable
from tests.thesis_example import TASK


@pytest.mark.parametrize(
    "error",
    [
        InvalidInput("tasks[0].start.x", "a finite number", float("nan")),
        FormatError("depot.yaml", "line 3", "valid YAML", "mapping values are not allowed"),
        NotFound("spec", "warehouse"),
        Conflict("session s1: iteration 3 is not pending (iteration 2 is pending)"),
        PlanningError("task t: the goal is unreachable from the start"),
        Unavailable("the planner pool of site a", retry_after_s=2.0),
    ],
    ids=lambda e: type(e).__name__,
)
def test_an_error_reply_is_rebuilt_as_the_error_raised(error: Exception) -> None:
    with pytest.raises(type(error)) as err:
        unpack(encode_error(error))
    assert str(err.value) == str(error) and err.value.details() == error.details()  # type: ignore[attr-defined]


def test_an_unexpected_exception_is_internal_without_its_details() -> None:
    with pytest.raises(Exception, match="KeyError in the service") as err:
        unpack(encode_error(KeyError("/srv/secret/path")))
    assert "/srv" not in str(err.value)


def test_a_got_value_is_cut_short() -> None:
    err = InvalidInput("name", "a short name", "x" * 10_000)
    assert len(err.message) < 120 and err.got is not None and err.got.endswith("…")
    again = InvalidInput(err.field or "", err.expected or "", err.got)
    assert again.got == err.got  # an excerpt is not rendered twice


@pytest.mark.parametrize(("bad", "refused"), [(np.nan, True), (-np.inf, True), (np.inf, False), (-1e308, False)])
def test_an_array_on_the_bus_refuses_nan_and_minus_inf_and_names_its_field(bad: float, refused: bool) -> None:
    msg = pl.PlanBatch.model_construct(
        spec=pl.SpecRef(spec_id="wh", spec_version=1), tasks=[TaskMsg.of(TASK)], weights=np.array([[0.5, bad]])
    )
    payload = encode(msg)
    if refused:
        with pytest.raises(InvalidInput, match="weights") as err:
            decode(payload, pl.PlanBatch)
        assert "finite numbers" in str(err.value)
    else:
        assert decode(payload, pl.PlanBatch).weights[0, 1] == bad


def test_an_empty_list_is_an_empty_array_of_the_fields_rank_for_its_reader_to_count() -> None:
    empty = pl.PlanBatch.model_validate(
        {"spec": {"spec_id": "wh", "spec_version": 1}, "tasks": [TaskMsg.of(TASK).model_dump()], "weights": []}
    )
    assert empty.weights.shape == (0, 0)  # said "expected 2 dimension(s), got 1" before
    with pytest.raises(ValidationError, match="2 dimension"):  # a flat list of numbers is still refused
        pl.PlanBatch.model_validate(
            {"spec": {"spec_id": "wh", "spec_version": 1}, "tasks": [TaskMsg.of(TASK).model_dump()], "weights": [1.0]}
        )


REPLY = pl.EntropyReply(ratios=[1.0, 1.5])
WORKER = "planner worker w1 (entropy)"


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        (encode(REPLY) + pack({"ratios": [2.0]}), "payload: expected one msgpack document, got 21 more bytes after it"),
        (b"\x91" * 2000 + b"\x01", "payload: expected msgpack nested at most 512 deep"),  # it said 'StackError'
        (b"\xc1", "payload: expected valid msgpack, got FormatError"),
        (encode(REPLY)[:-3], "payload: expected valid msgpack, got ValueError"),
    ],
    ids=["trailing-document", "too-deep", "malformed", "cut-short"],
)
def test_a_payload_that_is_not_one_msgpack_document_is_one_invalid_input_saying_so(
    payload: bytes, message: str
) -> None:
    with pytest.raises(InvalidInput) as err:
        decode(payload, pl.EntropyReply)
    assert type(err.value) is InvalidInput and err.value.message == message and err.value.field == "payload"
    assert err.value.__cause__ is None and err.value.__suppress_context__  # no msgpack exception behind it


def test_a_reply_that_cannot_be_read_names_its_sender_and_may_be_retried() -> None:
    with pytest.raises(BadReply) as err:
        decode_reply(encode(REPLY) + b"\x00\x00\x00", pl.EntropyReply, WORKER)
    assert isinstance(err.value, Unavailable) and err.value.retry_after_s == 1.0
    assert err.value.message == (
        "the reply of planner worker w1 (entropy) could not be read"
        " (payload: expected one msgpack document, got 3 more bytes after it); retry in 1 s"
    )
    assert (err.value.field, err.value.expected) == ("payload", "one msgpack document")
    with pytest.raises(BadReply, match=r"^the reply of .* \(ratios: expected a list, got 1\.0\); retry"):
        decode_reply(pack({"ratios": 1.0}), pl.EntropyReply, WORKER)  # readable, but not of the reply's form
    with pytest.raises(Unavailable) as across:  # passed on by a service (a worker's fetch from the store)
        unpack(encode_error(err.value))
    assert across.value.message == err.value.message and across.value.retry_after_s == 1.0


def test_an_error_reply_is_the_senders_error_and_a_good_reply_its_contract() -> None:
    refused = encode_error(InvalidInput("weights", "rows of 2 weights", [3]))
    with pytest.raises(InvalidInput) as err:  # the server's refusal, not a reply that cannot be read
        decode_reply(refused, pl.EntropyReply, WORKER)
    assert type(err.value) is InvalidInput and err.value.field == "weights"
    assert decode_reply(encode(REPLY), pl.EntropyReply, WORKER) == REPLY
