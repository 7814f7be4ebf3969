import msgpack
import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.planning.task import PlanResult, Pose, Task
from shared.wire import (
    SCHEMA_VERSION,
    PlanRequest,
    RemoteError,
    RobotPath,
    decode,
    encode,
    error_body,
    grid_from_wire,
    grid_to_wire,
    plan_reply,
    plan_reply_from_wire,
)


def test_plan_request_round_trip() -> None:
    req = PlanRequest(
        "a" * 64,
        "spec",
        3,
        (Task("t", Pose(1.0, 2.0, heading=2), Pose(3.0, 4.0, speed=0)),),
        np.array([[1.0, np.inf], [0.0, -0.5]]),
    )
    back = PlanRequest.from_wire(req.to_wire())
    assert back.tasks == req.tasks and back.spec_version == 3
    np.testing.assert_array_equal(back.weights, req.weights)


def test_plan_reply_round_trip() -> None:
    r = PlanResult(
        "t",
        np.array([4, 5, 6]),
        np.array([10, 11]),
        np.array([0, 1]),
        np.array([0.0, 1.0, 2.5]),
        2.5,
        np.array([1.0, 0.0]),
        3.5,
    )
    [[back]] = plan_reply_from_wire(plan_reply([[r]]))
    assert back.states.tolist() == [4, 5, 6] and back.cost == 3.5 and back.phi.tolist() == [1.0, 0.0]


def test_robot_path_and_map_round_trip() -> None:
    rp = RobotPath("r1", "spec", 2, "t", np.array([0.0, 1.0]), np.zeros((2, 4)), "revised")
    assert RobotPath.from_wire(rp.to_wire()).reason == "revised"
    from shared.maps.grid import OccupancyGrid

    g = OccupancyGrid(np.array([[0, 100], [-1, 0]], dtype=np.int8), 0.1, (1.0, 2.0), name="m")
    assert grid_from_wire(decode(encode({"map": grid_to_wire(g)}))["map"]).content_hash() == g.content_hash()


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b"", "payload"),
        (b"\xc1\xc1\xc1", "payload"),
        (msgpack.packb([1, 2]), "payload"),
        (msgpack.packb({"v": 99}), "v"),
        (msgpack.packb({"x": 1}), "v"),
    ],
)
def test_garbled_or_foreign_payloads_are_refused(payload: bytes, field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        decode(payload)
    assert err.value.field == field


def test_array_fields_are_checked_against_their_shape() -> None:
    good = PlanRequest("a" * 64, "s", 1, (Task("t", Pose(0, 0), Pose(1, 1)),), np.zeros((1, 2)))
    doc = msgpack.unpackb(good.to_wire())
    doc["weights"]["shape"] = [3, 2]
    with pytest.raises(InvalidInput) as err:
        PlanRequest.from_wire(msgpack.packb(doc))
    assert err.value.field == "weights.data"
    doc["weights"] = {"nd": "<f4", "shape": [1, 2], "data": b"\0" * 8}
    with pytest.raises(InvalidInput, match=r"weights\.nd"):
        PlanRequest.from_wire(msgpack.packb(doc))
    doc = msgpack.unpackb(good.to_wire())
    doc["tasks"][0]["start"]["x"] = "left"
    with pytest.raises(InvalidInput) as err:
        PlanRequest.from_wire(msgpack.packb(doc))
    assert err.value.field == "tasks[0].start.x"


def test_error_replies_carry_code_message_and_field() -> None:
    body = encode(error_body(InvalidInput("tasks[2].goal", "a pose")))
    with pytest.raises(RemoteError) as err:
        decode(body)
    assert (err.value.code, err.value.field) == ("invalid_input", "tasks[2].goal")
    assert msgpack.unpackb(body)["v"] == SCHEMA_VERSION
    with pytest.raises(RemoteError) as internal:
        decode(encode(error_body(ValueError("boom"))))
    assert internal.value.code == "internal" and "boom" in internal.value.message
