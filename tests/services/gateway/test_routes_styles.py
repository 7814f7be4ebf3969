"""Errors about uploaded drives name the file, whichever side found them; form JSON errors say what was wrong."""

from __future__ import annotations

import pytest

from services.gateway.routes_styles import by_file, json_form, learned_from
from shared.errors import FormatError, InvalidInput, PlanningError

NAMES = ["north.csv", "yard loop.csv"]


def test_a_workers_error_about_a_drive_names_its_file() -> None:
    goal = InvalidInput("demonstrations[1].goal", "a goal at least one lattice step (1 m) from the start", "0.02 m")
    named = by_file(goal, NAMES)
    assert isinstance(named, FormatError) and named.field == "yard loop.csv:goal"
    assert named.message.startswith("yard loop.csv:goal: expected a goal at least one lattice step")
    blocked = PlanningError("demonstrations[0]: start (40.50, 0.50) m is inside an obstacle", task_id="demo-0")
    blocked.field = "demonstrations[0].start"
    named = by_file(blocked, NAMES)
    assert isinstance(named, PlanningError) and named.field == "north.csv"
    assert named.message == "north.csv: start (40.50, 0.50) m is inside an obstacle"  # not "task demo-0"


@pytest.mark.parametrize("field", ["neighbourhood.step_m", "demonstrations[7].goal", None])
def test_other_errors_are_left_as_they_are(field: str | None) -> None:
    err = InvalidInput(field or "", "something")
    err.field = field
    assert by_file(err, NAMES) is err


def test_a_form_field_of_invalid_json_says_what_the_parser_found() -> None:
    with pytest.raises(InvalidInput) as err:
        json_form('{"step_m": 1', "neighbourhood")
    assert err.value.field == "neighbourhood" and err.value.expected == "a JSON object"
    assert str(err.value.got).startswith("invalid JSON: ")  # before: "got 'a valid JSON document (UTF-8)'"
    with pytest.raises(InvalidInput, match="nested at most 32 deep"):
        json_form("[" * 40 + "]" * 40, "family")
    with pytest.raises(InvalidInput, match="got 'list'"):
        json_form("[1]", "family")
    assert json_form("  ", "family") is None and json_form('{"tangents": [0.5]}', "family") == {"tangents": [0.5]}


def test_a_learned_versions_message_counts_its_drives() -> None:
    assert [learned_from(n) for n in (1, 2)] == ["learned from 1 demonstration", "learned from 2 demonstrations"]
