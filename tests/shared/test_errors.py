"""Errors cross a process pool as themselves: class, message and details survive pickling."""

from __future__ import annotations

import pickle
from concurrent.futures import ProcessPoolExecutor

import pytest

from shared.errors import (
    AlreadyExists,
    Conflict,
    Forbidden,
    FormatError,
    Internal,
    InvalidInput,
    NotFound,
    PlanningError,
    PrefleetError,
    TooLarge,
    Unavailable,
)

EACH = [
    InvalidInput("weights", "numbers", got=float("nan")),
    TooLarge("body", "at most 1 MiB"),
    FormatError("map.yaml", "line 3", "a resolution in metres"),
    NotFound("spec", "depot", field="assignments[2].spec_id"),
    AlreadyExists("spec", "depot"),
    PlanningError("goal unreachable", task_id="t1", end="goal"),
    Unavailable("planner (plan)", 2.0),
    Conflict("base_version 1 is not the latest (2)", field="base_version"),
    Forbidden("operator", "spec.write", ("admin", "fleet-manager")),
    Internal("boom"),
]


@pytest.mark.parametrize("err", EACH, ids=lambda e: type(e).__name__)
def test_an_error_pickles_to_the_same_class_message_and_details(err: PrefleetError) -> None:
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is type(err) and str(back) == str(err) and back.details() == err.details()


def _raise_in_worker(field: str) -> None:
    raise InvalidInput(field, "numbers (or +inf for a hard penalty)")


def test_an_error_raised_in_a_worker_process_reaches_the_caller() -> None:
    with ProcessPoolExecutor(1) as pool, pytest.raises(InvalidInput) as caught:
        pool.submit(_raise_in_worker, "weights").result()
    assert caught.value.field == "weights" and "expected numbers" in str(caught.value)
