"""The robot status report: a valid one round-trips, a bad value is one error naming its field."""

from __future__ import annotations

import math
from typing import Any

import pytest

from shared.contracts.base import decode, encode, pack
from shared.contracts.events import RobotStatus
from shared.errors import InvalidInput

DRIVING: dict[str, Any] = {
    "robot_id": "robot-1",
    "state": "driving",
    "seq": 4,
    "spec_id": "wh",
    "spec_version": 2,
    "x": 3.0,
    "y": 4.5,
    "heading": -1.0,
    "speed": 0.7,
    "progress": 0.4,
    "elapsed_s": 6.0,
    "stamp": 1.8e9,
}


def test_a_driving_and_an_idle_robot_round_trip() -> None:
    for doc in (DRIVING, {"robot_id": "robot-2", "state": "idle", "stamp": 1.8e9}):
        status = RobotStatus.model_validate(doc)
        assert decode(encode(status), RobotStatus) == status
    idle = RobotStatus.model_validate({"robot_id": "robot-2", "state": "idle", "stamp": 1.8e9})
    assert idle.seq is None and idle.x is None and idle.speed == 0.0


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"robot_id": "a/b"}, "robot_id"),
        ({"state": "flying"}, "state"),
        ({"x": math.nan}, "x"),
        ({"y": 1e9}, "y"),
        ({"heading": 4.0}, "heading"),
        ({"speed": -0.1}, "speed"),
        ({"speed": math.inf}, "speed"),
        ({"progress": 1.5}, "progress"),
        ({"elapsed_s": -1.0}, "elapsed_s"),
        ({"stamp": 0.0}, "stamp"),
        ({"stamp": "now"}, "stamp"),
        ({"seq": -1}, "seq"),
        ({"spec_version": 0}, "spec_version"),
        ({"spec_id": None}, "seq"),  # a path is seq, spec and version together
        ({"heading": None}, "x"),  # a pose is x, y and heading together
        ({"seq": None, "spec_id": None, "spec_version": None}, "state"),  # driving what?
        ({"state": "idle"}, "state"),  # idle with a path
        ({"x": None, "y": None, "heading": None, "state": "arrived"}, "state"),  # arrived where?
        ({"colour": "red"}, "colour"),
    ],
)
def test_a_bad_value_is_one_invalid_input_naming_its_field(change: dict[str, Any], field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        decode(pack({**DRIVING, **change}), RobotStatus)
    assert err.value.field == field, err.value.message
    assert err.value.expected


def test_a_stopped_robot_may_keep_its_last_path_and_pose_or_know_neither() -> None:
    assert RobotStatus.model_validate({**DRIVING, "state": "stopped", "speed": 0.0}).seq == 4
    unknown = {"robot_id": "robot-1", "state": "stopped", "seq": 5, "spec_id": "wh", "spec_version": 2, "stamp": 1.0}
    assert RobotStatus.model_validate(unknown).x is None
