"""The bus format's error envelope and array fields.

An error reply must come back as the error the server raised (an unexpected one as an internal
error without its details), a value quoted in an error is cut short, and an array field refuses
NaN and minus infinity by its name while an empty list is an empty array of the field's rank.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from shared.contracts import planner as pl
from shared.contracts.base import decode, encode, encode_error, unpack
from shared.contracts.common import TaskMsg
from shared.errors import Conflict, FormatError, InvalidInput, NotFound, PlanningError, Unavailable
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
