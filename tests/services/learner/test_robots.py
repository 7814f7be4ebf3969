"""Robot messages are ordered by their seq and their time even when the learner's clock goes back, and each
record names the driving style its path was planned on."""

from __future__ import annotations

from typing import Any

import numpy as np

from services.learner.robots import RobotPublisher, next_seq
from shared.contracts import store as st
from shared.contracts.base import decode
from shared.contracts.common import RobotPathMsg
from shared.contracts.events import RobotNotice
from shared.contracts.planner import StyleRef
from shared.planning.task import PlanResult


class Bus:
    """What the publisher puts, by key (it only ever calls ``put``)."""

    def __init__(self) -> None:
        self.puts: list[tuple[str, bytes]] = []

    def put(self, key: str, payload: bytes, **_: Any) -> None:
        self.puts.append((str(key), payload))


def test_the_next_seq_rises_above_the_last_and_above_the_clock() -> None:
    now = 1_800_000_000.25  # s since the epoch
    assert next_seq(0, now) == 1_800_000_000_250  # the first message (or a record before seqs) takes the clock
    assert next_seq(1_800_000_000_250, now) == 1_800_000_000_251  # many within one millisecond still rise
    assert next_seq(7, now) > 7  # a restart that lost the last records still sends a higher seq
    assert next_seq(1_900_000_000_000, now) == 1_900_000_000_001  # a clock set back does not lower it


def test_a_clock_set_back_neither_lowers_the_seq_nor_dates_a_record_before_the_last() -> None:
    clock = iter([2_000.0, 1_000.0])  # the second message is sent after the clock went back 1000 s
    stored: list[st.StoredRobotPath] = []
    bus = Bus()
    pub = RobotPublisher(bus, "s", persist=stored.extend, clock=lambda: next(clock))  # type: ignore[arg-type]
    assert pub.withdraw("r1", "wh", 1, "unassigned: first")
    assert pub.withdraw("r1", "wh", 2, "unassigned: second")
    assert pub.flush()
    paths = [decode(p, RobotPathMsg) for k, p in bus.puts if k.endswith("/path")]
    assert [m.reason for m in paths] == ["unassigned: first", "unassigned: second"]
    assert paths[1].seq > paths[0].seq == 2_000_000
    # spec_store keeps a robot's record of the latest time: the second is not dated before the first
    assert stored[-1].path.reason == "unassigned: second" and stored[-1].published_at == 2_000.0
    assert pub.paths()[0].published_at == 2_000.0 and pub.paths()[0].seq == paths[1].seq


def path(task_id: str) -> PlanResult:
    n = 3
    poses = np.array([[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0], [2.0, 0.0, 0.0, 1.0]])
    return PlanResult(
        task_id, np.arange(n), np.arange(n - 1), np.zeros(n - 1, dtype=np.int64), np.array([0.0, 1.0, 2.0]),
        2.0, np.zeros(1), 2.0, poses,
    )  # fmt: skip


def test_each_record_says_the_driving_style_its_path_was_planned_on_also_after_a_restart() -> None:
    tugger = StyleRef(robot_type="tugger", version=2, control_set="learned")
    stored: list[st.StoredRobotPath] = []
    bus = Bus()
    pub = RobotPublisher(bus, "s", persist=stored.extend)  # type: ignore[arg-type]
    assert pub.publish("r1", "wh", 1, path("a->b"), "assigned", style=tugger)
    assert pub.publish("r2", "wh", 1, path("a->b"), "assigned")
    assert pub.flush()
    notices = [decode(p, RobotNotice).robot for k, p in bus.puts if "/events/robot/" in k]
    assert [(r.robot_id, r.style) for r in notices] == [("r1", tugger), ("r2", None)]
    assert [r.style for r in pub.paths()] == [tugger, None]
    again = RobotPublisher(Bus(), "s")  # type: ignore[arg-type]
    again.load(stored)  # the learner restarted: the records come back from spec_store
    assert [r.style for r in again.paths()] == [tugger, None]
    assert pub.withdraw("r1", "wh", 1, "unassigned: no task in the fleet")
    assert pub.paths()[0].style is None  # a robot told to stop drives no style
