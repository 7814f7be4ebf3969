"""The simulated robots' driving and status reports, on a clock the test moves."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from services.robots.status import Drives, check_period, check_scale, report
from shared.contracts.events import RobotPathMsg, RobotStatus
from shared.errors import InvalidInput


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def path(seq: int, xs: list[float], times: list[float] | None = None) -> RobotPathMsg:
    n = len(xs)
    poses = np.array([[x, 1.0, 0.0, 2.0] for x in xs]) if n else np.zeros((0, 4))
    return RobotPathMsg(
        robot_id="r1",
        spec_id="wh",
        spec_version=3,
        task_id="a->b",
        times=np.array(times if times is not None else [2.0 * k for k in range(n)], dtype=float),
        poses=poses,
        reason="test",
        seq=seq,
    )


@pytest.fixture
def clock() -> Clock:
    return Clock()


def test_a_robot_is_idle_then_drives_its_path_then_arrives(clock: Clock) -> None:
    drives = Drives(["r1"], clock=clock, wall=lambda: 1.8e9)
    idle = drives.status("r1")
    assert (idle.state, idle.seq, idle.x, idle.stamp) == ("idle", None, None, 1.8e9)
    drives.start(path(7, [0.0, 4.0, 8.0]))  # 4 s long
    assert drives.changed.is_set()
    clock.now += 1.0
    s = drives.status("r1")
    assert (s.state, s.seq, s.spec_id, s.spec_version) == ("driving", 7, "wh", 3)
    assert (s.x, s.y, s.speed, s.progress, s.elapsed_s) == pytest.approx((2.0, 1.0, 2.0, 0.25, 1.0))
    assert drives.next_arrival() == pytest.approx(clock.now + 3.0)
    clock.now += 3.0
    done = drives.status("r1")
    assert (done.state, done.x, done.speed, done.progress) == ("arrived", 8.0, 0.0, 1.0)
    assert drives.next_arrival() is None  # told once


def test_a_new_path_is_driven_from_its_start_and_a_stop_leaves_the_robot_where_it_was(clock: Clock) -> None:
    drives = Drives(["r1"], clock=clock)
    drives.start(path(1, [0.0, 4.0]))
    clock.now += 1.0
    drives.start(path(2, [10.0, 14.0]))  # planned from a point of interest, not from x=2
    assert drives.status("r1").x == 10.0
    clock.now += 1.0
    assert drives.status("r1").x == pytest.approx(12.0)
    drives.start(path(3, []))
    clock.now += 5.0
    stopped = drives.status("r1")
    assert (stopped.state, stopped.seq, stopped.speed) == ("stopped", 3, 0.0)
    assert stopped.x == pytest.approx(12.0)


def test_a_stop_before_any_path_knows_no_position(clock: Clock) -> None:
    drives = Drives(["r1"], clock=clock)
    drives.start(path(1, []))
    s = drives.status("r1")
    assert s.state == "stopped" and s.x is None and s.seq == 1


def test_the_time_scale_drives_faster(clock: Clock) -> None:
    drives = Drives(["r1"], time_scale=4.0, clock=clock)
    drives.start(path(1, [0.0, 4.0]))
    clock.now += 0.25
    assert drives.status("r1").x == pytest.approx(2.0)
    assert drives.next_arrival() == pytest.approx(clock.now + 0.25)


def test_a_path_out_of_the_contracts_range_is_refused_by_name(clock: Clock) -> None:
    drives = Drives(["r1"], clock=clock)
    drives.start(path(1, [1e8, 1e8]))
    with pytest.raises(InvalidInput) as err:
        drives.status("r1")
    assert err.value.field == "x"


def test_report_puts_every_robot_and_again_after_a_new_path(clock: Clock) -> None:
    drives = Drives(["r1", "r2"], clock=clock)
    got: list[RobotStatus] = []
    stop = threading.Event()
    first, again = threading.Event(), threading.Event()

    def put(robot: str, status: RobotStatus) -> None:
        assert robot == status.robot_id
        got.append(status)
        if len(got) == 2:
            first.set()
        if status.state == "driving":
            stop.set()
            again.set()

    t = threading.Thread(target=report, args=(put, drives, 60.0, stop))
    t.start()
    assert first.wait(10)
    assert [s.state for s in got] == ["idle", "idle"]
    drives.start(path(1, [0.0, 4.0]))  # reported at once, not after 60 s
    assert again.wait(10)
    drives.changed.set()
    t.join(10)
    assert not t.is_alive()


@pytest.mark.parametrize("bad", [-1.0, 0.01, float("nan"), float("inf")])
def test_a_bad_period_or_time_scale_is_refused_naming_the_flag(bad: float) -> None:
    with pytest.raises(InvalidInput, match="--status-period"):
        check_period(bad)
    with pytest.raises(InvalidInput, match="--time-scale"):
        check_scale(bad if bad != 0.01 else 0.0)
    assert check_period(0.0) == 0.0 and check_scale(2.0) == 2.0
