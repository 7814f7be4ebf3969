"""A robot with a bus user of its own, as README's "The fleet on the bus" tells an integrator to
run one: ordered messages (``seq``), a robot behind a router that starts late or restarts, a
second process with the same robot id, what its user may not do, back-to-back versions, and a
version written while the learner was down."""

from __future__ import annotations

import json
import os
import queue
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh

from services.bus.config import BusConfig
from services.bus.rpc import call_raw
from services.launcher import Proc, spawn, stop, wait_alive
from shared import keys
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import decode, encode
from shared.contracts.common import TaskMsg
from shared.contracts.events import RobotCurrent, RobotPathMsg
from shared.errors import Unavailable
from shared.sites.site import Site
from shared.sites.warehouse import generate_warehouse
from tests.integration.conftest import SITE, SITE_CFG, Fleet, open_fleet, store_site, wait_for
from tests.integration.gate_support import Gate
from tests.ports import free_port

AGVS = ("agv-1", "agv-2", "agv-3")  # each its own bus user receiving only its own path


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fleet]:
    with open_fleet(tmp_path_factory.mktemp("robot-client"), {a: (a,) for a in AGVS}) as f:
        f.spec_store()
        f.planner("w1")
        f.learner()
        store_site(f)
        yield f


@pytest.fixture(scope="module")
def site(fleet: Fleet) -> Site:
    return generate_warehouse(SITE_CFG)  # what store_site stored


@pytest.fixture
def robots(fleet: Fleet) -> Iterator[list[Proc]]:
    """The robot processes a test starts, stopped after it (their tokens go with them)."""
    started: list[Proc] = []
    yield started
    stop(started)


class Paths:
    """Every robot path on the bus, as the test's admin session receives them (never blocks Zenoh)."""

    def __init__(self, session: zenoh.Session) -> None:
        self.inbox: queue.Queue[RobotPathMsg] = queue.Queue()
        self.seen: list[RobotPathMsg] = []
        self.sub = session.declare_subscriber(
            keys.robot_paths_all(SITE), lambda s: self.inbox.put(decode(s.payload.to_bytes(), RobotPathMsg))
        )

    def next(self, robot: str, where: Any = None, timeout: float = 30.0) -> RobotPathMsg:
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                m = self.inbox.get(timeout=left)
            except queue.Empty:
                break
            self.seen.append(m)
            if m.robot_id == robot and (where is None or where(m)):
                return m
        raise AssertionError(f"no path for {robot} within {timeout} s")

    def close(self) -> None:
        self.sub.undeclare()  # type: ignore[no-untyped-call]


@pytest.fixture
def paths(fleet: Fleet) -> Iterator[Paths]:
    p = Paths(fleet.session)
    yield p
    p.close()


def assign(fleet: Fleet, site: Site, *pairs: tuple[str, int]) -> ln.RobotsRefreshReply:
    """The fleet document: robot ``r`` on the site's task ``k`` for each pair."""
    doc = st.FleetDoc(
        assignments=[st.AssignmentMsg(robot_id=r, spec_id="wh", task=TaskMsg.of(site.tasks[k])) for r, k in pairs]
    )
    return fleet.call(60)(ops.ROBOTS_ASSIGN, ln.RobotsAssign(doc=doc))


def current(fleet: Fleet, robot: str) -> RobotPathMsg | None:
    return fleet.call()(ops.ROBOT_CURRENT, RobotCurrent(), subject=robot).path


def robot_process(
    fleet: Fleet, started: list[Proc], name: str, robot: str, record: Path, *, connect: int | None = None
) -> Proc:
    """``prefleet robots --ids ROBOT`` logged in as the robot's own user (not waited for)."""
    bus = fleet.bus_args(robot)
    if connect is not None:
        bus[bus.index("--connect") + 1] = f"tls/127.0.0.1:{connect}"
    proc = spawn(name, ["robots", "--ids", robot, "--record", str(record), *bus], log_dir=fleet.tmp / "logs")
    started.append(proc)
    return proc


def recorded(record: Path, n: int) -> list[dict[str, Any]]:
    """The first ``n`` lines a robot recorded, once it has recorded them."""

    def lines() -> list[dict[str, Any]]:
        got = [json.loads(line) for line in record.read_text().splitlines()] if record.exists() else []
        return got if len(got) >= n else []

    return wait_for(lines, 30, f"{n} path(s) in {record.name}")[:n]  # type: ignore[no-any-return]


def logged(proc: Proc, text: str) -> None:
    assert proc.log_path is not None
    wait_for(lambda: text in proc.log_path.read_text(errors="replace"), 30, f"{text!r} in {proc.name}'s log")


def test_every_message_to_a_robot_has_a_higher_seq_also_after_a_learner_restart(
    fleet: Fleet, site: Site, paths: Paths
) -> None:
    assign(fleet, site, ("agv-1", 0), ("agv-2", 1))
    first = paths.next("agv-1")
    assert first.seq > 0
    now = current(fleet, "agv-1")
    assert now is not None and now.seq == first.seq  # the answer to robots/current is that message
    assign(fleet, site, ("agv-2", 1))
    stop = paths.next("agv-1")
    assert stop.poses.shape == (0, 4) and stop.seq > first.seq
    [learner] = [p for p in fleet.procs if p.name == "learner" and p.popen.poll() is None]
    fleet.kill(learner, "learner")
    fleet.learner()
    kept = current(fleet, "agv-1")
    assert kept is not None and (kept.seq, kept.reason) == (stop.seq, stop.reason)  # in spec_store with its seq
    view = {r.robot_id: r for r in fleet.call()(ops.ROBOTS_PATHS, ln.RobotPaths()).robots}
    assert view["agv-1"].seq == stop.seq
    assign(fleet, site, ("agv-1", 0), ("agv-2", 1))
    again = paths.next("agv-1")
    assert again.seq > stop.seq and np.array_equal(again.poses, first.poses)


def test_a_robot_drives_the_newest_message_and_drops_stale_garbled_and_foreign_ones(
    fleet: Fleet, site: Site, paths: Paths, robots: list[Proc], tmp_path: Path
) -> None:
    assign(fleet, site, ("agv-2", 2))
    sent = paths.next("agv-2")
    robot = robot_process(fleet, robots, "agv-2", "agv-2", tmp_path / "agv-2.jsonl")
    wait_alive(fleet.session, SITE, "robots", "agv-2", timeout=60, proc=robot)
    [asked] = recorded(tmp_path / "agv-2.jsonl", 1)  # it asked for its current path on start
    assert (asked["seq"], asked["task_id"]) == (sent.seq, sent.task_id)
    key = keys.robot_path(SITE, "agv-2")
    with fleet.client("learner") as learner:  # only the learner's user may publish a robot's path
        stale = sent.model_copy(update={"seq": sent.seq - 1, "task_id": "stale"})
        foreign = sent.model_copy(update={"robot_id": "agv-3", "seq": sent.seq + 5, "task_id": "foreign"})
        for payload in (encode(stale), b"\x93garbled", encode(foreign), encode(sent)):
            learner.put(key, payload)
        newer = sent.model_copy(update={"seq": sent.seq + 1, "task_id": "newer"})
        learner.put(key, encode(newer))
        lines = recorded(tmp_path / "agv-2.jsonl", 2)
    assert [(x["seq"], x["task_id"]) for x in lines] == [(sent.seq, sent.task_id), (newer.seq, "newer")]
    assert robot.popen.poll() is None
    logged(robot, "ignored a path message")


@contextmanager
def edge_router(fleet: Fleet, port: int) -> Iterator[None]:
    """A router of the robot's own on ``port``, peered with the fleet's (a robot on another network)."""
    store = fleet.secrets
    cfg = BusConfig(
        site=SITE,
        mode="router",
        connect=(f"tls/127.0.0.1:{fleet.port}",),
        listen=(f"tls/127.0.0.1:{port}",),
        credentials=store.credentials("router"),
        router_auth=store.router_auth(SITE, fleet.robot_groups),
    )
    with zenoh.open(cfg.zenoh_config()):
        yield


def test_a_robot_waits_for_its_router_and_asks_again_after_the_router_restarts(
    fleet: Fleet, site: Site, paths: Paths, robots: list[Proc], tmp_path: Path
) -> None:
    assign(fleet, site, ("agv-3", 3))
    first = paths.next("agv-3")
    port, record = free_port(), tmp_path / "agv-3.jsonl"
    robot = robot_process(fleet, robots, "agv-3-edge", "agv-3", record, connect=port)
    logged(robot, "trying again")  # started before its router: it waits instead of exiting
    with edge_router(fleet, port):
        wait_alive(fleet.session, SITE, "robots", "agv-3", timeout=60, proc=robot)
        assert recorded(record, 1)[0]["seq"] == first.seq
    token = keys.alive(SITE, "robots", "agv-3")
    wait_for(lambda: not any(r.ok for r in fleet.session.liveliness().get(token)), 30, "agv-3's token gone")
    assign(fleet, site, ("agv-3", 4))  # sent while the robot's router is down: it misses this message
    moved = paths.next("agv-3")
    with edge_router(fleet, port):
        line = recorded(record, 2)[1]  # reconnected, it saw the learner's token and asked again
    assert (line["seq"], line["task_id"]) == (moved.seq, moved.task_id)
    assert robot.popen.poll() is None


def test_a_second_process_for_a_robot_waits_until_the_first_stops(
    fleet: Fleet, site: Site, paths: Paths, robots: list[Proc], tmp_path: Path
) -> None:
    assign(fleet, site, ("agv-1", 0))  # it has a path to ask for
    one = robot_process(fleet, robots, "agv-1-one", "agv-1", tmp_path / "one.jsonl")
    wait_alive(fleet.session, SITE, "robots", "agv-1", timeout=60, proc=one)
    recorded(tmp_path / "one.jsonl", 1)  # its current path
    two = robot_process(fleet, robots, "agv-1-two", "agv-1", tmp_path / "two.jsonl")
    logged(two, "agv-1 driven by another process")
    assign(fleet, site, ("agv-1", 5))
    sent = paths.next("agv-1", where=lambda m: m.task_id == site.tasks[5].task_id)
    assert recorded(tmp_path / "one.jsonl", 2)[1]["seq"] == sent.seq
    assert (tmp_path / "two.jsonl").read_text() == ""  # it never subscribed: it recorded nothing (opened at start)
    os.kill(one.popen.pid, signal.SIGTERM)
    one.popen.wait(timeout=15)
    [took_over] = recorded(tmp_path / "two.jsonl", 1)  # then it declared the token and asked
    assert took_over["seq"] == sent.seq


def text_of(proc: Proc) -> str:
    assert proc.log_path is not None
    return proc.log_path.read_text(errors="replace")


DRIVING, WAITING = "listening on site", "agv-1 driven by another process"


@pytest.mark.parametrize("round_", range(3))
def test_two_processes_started_together_for_one_robot_elect_one_driver_and_the_other_takes_over(
    fleet: Fleet, site: Site, paths: Paths, robots: list[Proc], tmp_path: Path, *, round_: int
) -> None:
    assign(fleet, site, ("agv-1", 0))
    token = keys.alive(SITE, "robots", "agv-1")
    wait_for(lambda: not any(r.ok for r in fleet.session.liveliness().get(token)), 30, "agv-1 driven by nobody")
    with Gate(fleet.port, 2) as gate:  # both sessions open at the same instant
        pair = [
            robot_process(fleet, robots, f"agv-1-{round_}{k}", "agv-1", tmp_path / f"{k}.jsonl", connect=gate.port)
            for k in "ab"
        ]
        # one drives (a candidate that saw the other first waits, then drives once the other withdrew)
        [driver] = wait_for(lambda: [p for p in pair if DRIVING in text_of(p)], 60, "a driver")
        [waiter] = [p for p in pair if p is not driver]
        wait_for(lambda: WAITING in text_of(waiter), 30, "the other one waiting")
        record = {p.name: tmp_path / f"{p.name[-1]}.jsonl" for p in pair}
        recorded(record[driver.name], 1)  # its current path, asked for on start
        assign(fleet, site, ("agv-1", 5))
        sent = paths.next("agv-1", where=lambda m: m.task_id == site.tasks[5].task_id)
        assert recorded(record[driver.name], 2)[1]["seq"] == sent.seq
        assert DRIVING not in text_of(waiter), text_of(waiter)  # before: both drove, now and then
        assert record[waiter.name].read_text() == ""
        os.kill(driver.popen.pid, signal.SIGKILL)  # its tokens go with its connection
        driver.popen.wait(timeout=15)
        [took_over] = recorded(record[waiter.name], 1)
        assert took_over["seq"] == sent.seq and waiter.popen.poll() is None
        stop([waiter])


def test_a_robots_user_holds_and_reads_nothing_of_another_robot(fleet: Fleet) -> None:
    with fleet.client("agv-1") as agv:
        mine = agv.liveliness().declare_token(keys.alive(SITE, "robots", "agv-1"))
        theirs = agv.liveliness().declare_token(keys.alive(SITE, "robots", "agv-2"))
        learner_seen: queue.Queue[str] = queue.Queue()
        watch = agv.liveliness().declare_subscriber(
            keys.alive_all(SITE, "learner"), lambda s: learner_seen.put(str(s.key_expr)), history=True
        )
        assert learner_seen.get(timeout=10) == keys.alive(SITE, "learner", "main")  # it may watch the learner
        with pytest.raises(Unavailable):
            call_raw(agv, keys.learner(SITE, "robots/current", "agv-2"), encode(RobotCurrent()), timeout=5)
        every = keys.alive_all(SITE, "robots")
        tokens = wait_for(
            lambda: {str(r.ok.key_expr) for r in fleet.session.liveliness().get(every) if r.ok}, 10, "agv-1's token"
        )
        assert tokens == {keys.alive(SITE, "robots", "agv-1")}  # agv-2's was dropped by the router
        for t in (watch, theirs, mine):
            t.undeclare()  # type: ignore[no-untyped-call]


def test_two_versions_written_back_to_back_leave_the_robots_on_the_newer(
    fleet: Fleet, site: Site, paths: Paths
) -> None:
    assign(fleet, site, ("agv-1", 0))  # it drives task 0 now, whatever the tests before it did
    call = fleet.call(60)
    latest = call(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
    assert latest.lattice is not None
    blocked = latest.lattice.model_copy(update={"footprint_radius_m": 4.0})  # every start inside a wall
    base, versions = latest.version, []
    for lattice in (blocked, latest.lattice):
        req = st.SpecUpdate(
            spec_id="wh", base_version=base, geojson=latest.geojson, author="t", message="m", lattice=lattice
        )
        base = call(ops.SPEC_UPDATE, req).version
        versions.append(base)
    newer = versions[-1]
    driving = paths.next("agv-1", where=lambda m: m.spec_version == newer)
    assert driving.poses.shape[0] > 1
    call(ops.ROBOTS_REFRESH, ln.RobotsRefresh(spec_id="wh"))  # every re-plan of "wh" before it is done
    now = current(fleet, "agv-1")
    assert now is not None and (now.spec_version, now.seq) == (newer, driving.seq)
    while not paths.inbox.empty():
        paths.seen.append(paths.inbox.get_nowait())
    after = [(m.spec_version, m.reason) for m in paths.seen if m.robot_id == "agv-1" and m.seq > driving.seq]
    assert not after  # pre-fix: (older, "spec wh version <older> cannot plan it: ...") came after the newer path


def live(fleet: Fleet, name: str) -> Proc:
    [proc] = [p for p in fleet.procs if p.name == name and p.popen.poll() is None]
    return proc


def test_a_version_written_while_the_learner_was_down_reaches_the_robots_when_it_starts(
    fleet: Fleet, site: Site, paths: Paths
) -> None:
    assign(fleet, site, ("agv-2", 1))
    before = current(fleet, "agv-2")
    assert before is not None
    fleet.kill(live(fleet, "learner"), "learner")
    call = fleet.call(60)
    latest = call(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
    req = st.SpecUpdate(spec_id="wh", base_version=latest.version, geojson=latest.geojson, author="t", message="m")
    missed = call(ops.SPEC_UPDATE, req).version  # announced to nobody: the learner is down
    learner = fleet.learner()
    moved = paths.next("agv-2", where=lambda m: m.spec_version == missed)  # before the fix: never
    assert moved.seq > before.seq and np.array_equal(moved.poses, before.poses)  # same rules, the newer version
    logged(learner, f"spec wh version {missed}: caught up robots agv-2")
