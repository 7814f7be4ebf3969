"""The gateway keeps each robot's last status report; garbled and mislabelled ones are dropped and counted."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, generate_latest

from services.gateway.robot_status import RobotStatuses
from shared import keys
from shared.contracts.base import encode, pack
from shared.contracts.events import RobotStatus

SITE = "s"


def status(robot: str, x: float) -> RobotStatus:
    return RobotStatus(
        robot_id=robot, state="driving", seq=1, spec_id="wh", spec_version=1, x=x, y=0.0, heading=0.0, stamp=1.8e9
    )


class Clock:
    now = 50.0

    def __call__(self) -> float:
        return self.now


def test_the_last_report_of_each_robot_is_kept_with_its_age() -> None:
    clock = Clock()
    got = RobotStatuses(clock=clock)
    assert got.last() == {}
    got.receive(keys.robot_status(SITE, "r1"), encode(status("r1", 1.0)))
    clock.now += 2.0
    got.receive(keys.robot_status(SITE, "r1"), encode(status("r1", 3.0)))
    got.receive(keys.robot_status(SITE, "r2"), encode(status("r2", 9.0)))
    clock.now += 1.5
    last = got.last()
    assert last["r1"][0].x == 3.0 and last["r1"][1] == 1.5
    assert last["r2"][0].x == 9.0


def counted(got: RobotStatuses, reason: str) -> float:
    registry = CollectorRegistry()
    registry.register(got)  # type: ignore[arg-type]
    text = generate_latest(registry).decode()
    line = next(
        x
        for x in text.splitlines()
        if x.startswith(f'prefleet_gateway_robot_status_dropped_total{{reason="{reason}"}}')
    )
    return float(line.rsplit(" ", 1)[1])


def test_garbled_reports_and_reports_naming_another_robot_are_dropped_and_counted() -> None:
    got = RobotStatuses()
    got.receive(keys.robot_status(SITE, "r1"), encode(status("r1", 1.0)))
    assert got.receive(keys.robot_status(SITE, "r1"), b"\xc1garbled") is None
    assert got.receive(keys.robot_status(SITE, "r1"), pack({**status("r1", 2.0).model_dump(), "speed": -4.0})) is None
    assert got.receive(keys.robot_status(SITE, "r1"), encode(status("r2", 5.0))) is None  # r1 speaking for r2
    assert counted(got, "garbled") == 2 and counted(got, "robot_id") == 1
    assert set(got.last()) == {"r1"} and got.last()["r1"][0].x == 1.0  # nothing kept from them


def test_the_reports_heard_since_the_last_push_go_out_together_each_robot_once() -> None:
    """Each report was one push event per open page: a hundred robots at 1 Hz were a hundred
    events a second, and a page that fell 256 behind was told to fetch everything again."""
    clock = Clock()
    got = RobotStatuses(clock=clock)
    assert got.fresh() == []
    for k in range(100):
        got.receive(keys.robot_status(SITE, f"r{k % 50:02d}"), encode(status(f"r{k % 50:02d}", float(k))))
    clock.now += 0.25
    push = got.fresh()
    assert [p["robot_id"] for p in push] == [f"r{k:02d}" for k in range(50)]  # the last report of each
    assert [p["status"]["x"] for p in push] == [float(k + 50) for k in range(50)]  # type: ignore[index]
    assert {p["status_age_s"] for p in push} == {0.25}
    assert got.fresh() == []  # nothing heard since
    got.receive(keys.robot_status(SITE, "r07"), encode(status("r07", -1.0)))
    got.receive(keys.robot_status(SITE, "r08"), b"garbled")
    assert [p["robot_id"] for p in got.fresh()] == ["r07"]
