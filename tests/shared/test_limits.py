"""Limits: one settings object, overridden by environment and flags, and the document check."""

from __future__ import annotations

import pytest

from shared.errors import InvalidInput, TooLarge, excerpt
from shared.limits import DEFAULT_LIMITS, check_document, limits_from


def test_environment_then_flags_override_the_defaults() -> None:
    env = {"PREFLEET_LIMIT_MAP_CELLS": "4_000_000", "PREFLEET_LIMIT_TASKS": "5", "OTHER": "x"}
    limits = limits_from(env, ["tasks=7"])
    assert limits.map_cells == 4_000_000 and limits.tasks == 7 and limits.rules == DEFAULT_LIMITS.rules
    for bad_env, bad_flags in (
        ({"PREFLEET_LIMIT_NOPE": "1"}, []),
        ({}, ["tasks"]),
        ({}, ["tasks=-1"]),
        ({}, ["tasks=x"]),
    ):
        with pytest.raises(InvalidInput):
            limits_from(bad_env, bad_flags)


@pytest.mark.parametrize(
    ("doc", "error", "field"),
    [
        ([[[[1]]]], InvalidInput, "[0][0][0]"),
        ({"a": {"b": 2**60}}, InvalidInput, "a.b"),
        ({"a": float("nan")}, InvalidInput, "a"),
        ({"a": ["\ud800"]}, InvalidInput, "a[0]"),
        ({"\udc80": 1}, InvalidInput, "body key"),
        ({"a": "x" * 11}, TooLarge, "a"),
    ],
)
def test_a_document_too_deep_or_with_unstorable_values_is_refused(doc: object, error: type, field: str) -> None:
    with pytest.raises(error) as err:
        check_document(doc, max_depth=3, max_chars=10)
    assert err.value.field == field  # type: ignore[attr-defined]


def test_a_deep_document_is_checked_without_recursion() -> None:
    doc: object = 1
    for _ in range(100_000):
        doc = [doc]
    with pytest.raises(InvalidInput):
        check_document(doc, max_depth=32, max_chars=10)
    check_document({"a": [1, 2.5, None, True, "ok"]}, max_depth=3, max_chars=10)  # a fine one passes


def test_an_excerpt_of_a_huge_value_is_short_and_cheap() -> None:
    shared: list[object] = ["lol"] * 9
    for _ in range(12):  # 9**13 items when expanded: an alias bomb's shape
        shared = [shared] * 9
    assert len(excerpt(shared)) <= 60
