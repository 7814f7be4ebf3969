import pytest
import zenoh
from pydantic import TypeAdapter, ValidationError

from shared import keys
from shared.contracts.common import Id
from shared.contracts.ops import op_named
from shared.errors import InvalidInput


def subject(service: str, op: str) -> str | None:
    kind = op_named(service, op).subject  # type: ignore[arg-type]
    return {"caller": "gateway", "robot_id": "robot-1", None: None}[kind]


def every_key() -> list[str]:
    s = "site-a"
    return [
        *(keys.store(s, op, subject("store", op)) for op in keys.STORE_OPS),
        keys.store_all(s),
        keys.spec_version(s, "spec1", 3),
        keys.spec_versions_all(s),
        *(keys.planner(s, "w-1", op) for op in keys.PLANNER_OPS),
        *(keys.learner(s, op, subject("learner", op)) for op in keys.LEARNER_OPS),
        *(keys.learner(s, op, keys.ANY) for op in keys.LEARNER_OPS if subject("learner", op)),
        keys.learner_all(s),
        keys.alive(s, "planner", "w-1"),
        keys.alive_all(s, "planner"),
        keys.robot_instance(s, "r1", "0a1b"),
        keys.robot_instances(s, "r1"),
        keys.robot_path(s, "r1"),
        keys.robot_paths_all(s),
        keys.robot_status(s, "r1"),
        keys.robot_statuses_all(s),
        *(keys.learner_event(s, kind, "t1") for kind in keys.EVENT_KINDS),
        keys.learner_events_all(s),
        *(keys.learner_events_all(s, kind) for kind in keys.EVENT_KINDS),
    ]


@pytest.mark.parametrize("key", every_key())
def test_every_key_is_a_valid_zenoh_key_expression(key: str) -> None:
    assert str(zenoh.KeyExpr(key)) == key
    assert key.startswith("prefleet/@v1/site-a/") and not key.startswith("@")


def test_ids_are_segments_and_varying_parts_come_last() -> None:
    assert keys.spec_version("s", "spec1", 3) == "prefleet/@v1/s/spec/spec1/3"
    assert keys.robot_path("s", "r7").split("/")[-2] == "r7"
    assert keys.robot_status("s", "r7").split("/")[-2] == "r7"
    assert not zenoh.KeyExpr(keys.robot_paths_all("s")).intersects(zenoh.KeyExpr(keys.robot_status("s", "r7")))
    assert keys.last_segment(keys.alive("s", "planner", "w9")) == "w9"
    assert zenoh.KeyExpr(keys.alive_all("s", "planner")).intersects(zenoh.KeyExpr(keys.alive("s", "planner", "w9")))


@pytest.mark.parametrize("bad", ["", "a/b", "*", "**", "-x", "x y", "a" * 65, "$x"])
def test_ids_that_would_break_keys_are_refused(bad: str) -> None:
    with pytest.raises(InvalidInput):
        keys.robot_path("site", bad)


IDS = [
    "a",
    "R2",
    "robot-1",
    "x.y_z-9",
    "a" * 64,
    "a" * 65,
    "",
    "-x",
    ".x",
    "_x",
    "a/b",
    "x y",
    "robot-1\n",
    "\nx",
    "x\r",
    "d\u00e9p\u00f4t",
    "\uff11",
    "*",
    "$x",
    "a\x00",
]


@pytest.mark.parametrize("value", IDS)
def test_the_keys_and_the_contracts_accept_and_refuse_the_same_ids(value: str) -> None:
    try:
        TypeAdapter(Id).validate_python(value)
        contract = True
    except ValidationError:
        contract = False
    try:
        keys.check_id("id", value)
        key = True
    except InvalidInput:
        key = False
    assert key == contract, f"{value!r}: keys {'accepts' if key else 'refuses'} it, the contracts do not"


def test_a_robot_process_token_is_under_its_robot_and_names_the_service_robots() -> None:
    one, every = keys.robot_instance("s", "learner", "9f"), keys.robot_instances("s", "learner")
    assert zenoh.KeyExpr(every).includes(zenoh.KeyExpr(one)) and keys.last_segment(one) == "9f"
    assert not zenoh.KeyExpr(every).intersects(zenoh.KeyExpr(keys.alive("s", "robots", "learner")))
    assert keys.alive_service(one) == keys.alive_service(keys.alive("s", "robots", "learner")) == "robots"
    assert keys.alive_service(keys.alive("s", "learner", "main")) == "learner"  # a robot named learner is a robot
    with pytest.raises(InvalidInput, match="key"):
        keys.alive_service(keys.robot_path("s", "r1"))


def test_an_id_with_a_trailing_newline_is_refused_as_a_key_segment() -> None:
    with pytest.raises(InvalidInput, match="robot_id"):
        keys.robot_path("site", "robot-1\n")  # before: accepted ($ matched before the newline)


def test_unknown_operations_and_versions_are_refused() -> None:
    with pytest.raises(InvalidInput):
        keys.store("s", "drop/everything")
    with pytest.raises(InvalidInput):
        keys.spec_version("s", "spec", 0)


def test_a_write_names_its_caller_last_and_a_read_has_no_caller() -> None:
    assert keys.store("s", "spec/create", "gateway") == "prefleet/@v1/s/store/spec/create/by/gateway"
    assert keys.learner("s", "robots/current", "robot-7") == "prefleet/@v1/s/learner/robots/current/robot-7"
    served = zenoh.KeyExpr(keys.store("s", "spec/create", keys.ANY))
    assert served.intersects(zenoh.KeyExpr(keys.store("s", "spec/create", "learner")))
    assert not served.intersects(zenoh.KeyExpr(keys.store("s", "spec/create", "a") + "/by/b"))
    with pytest.raises(InvalidInput, match="caller"):
        keys.store("s", "spec/create")  # a write without its caller
    with pytest.raises(InvalidInput, match="subject"):
        keys.store("s", "spec/get", "gateway")  # a read has none
    for bad in ("", "a/b", "**", "x y"):
        with pytest.raises(InvalidInput):
            keys.store("s", "spec/create", bad)


def test_the_notices_of_one_kind_match_that_kinds_notices_only() -> None:
    robots = zenoh.KeyExpr(keys.learner_events_all("s", "robot"))
    assert robots.intersects(zenoh.KeyExpr(keys.learner_event("s", "robot", "r1")))
    assert not robots.intersects(zenoh.KeyExpr(keys.learner_event("s", "session", "s1")))
    assert zenoh.KeyExpr(keys.learner_events_all("s")).includes(robots)
    with pytest.raises(InvalidInput) as err:
        keys.learner_events_all("s", "fleet")
    assert err.value.field == "kind"
