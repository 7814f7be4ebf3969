"""The secured bus with a real router and real services: who may not connect, and who may not write.

A query the router denies never reaches the queryable and the querier gets no reply at all
(``Unavailable``); a query that reaches it with an empty body gets an ``invalid_input`` error
reply. So every write below is sent with an empty body: an error reply proves that the caller
may write, no reply proves that the router refused it, and nothing is changed either way.
A denied put, token or queryable is dropped silently, so those checks look at the receiving end.
"""

from __future__ import annotations

import json
import queue
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path

import pytest
import zenoh

from services.bus import security
from services.bus.config import client_config
from services.bus.rpc import BusClient, call_raw
from services.planner.dispatcher import WorkerPool
from shared import keys
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import pack, unpack
from shared.errors import PrefleetError, Unavailable
from tests.integration.conftest import SITE, Fleet, open_fleet, store_site

USERS = ("spec_store", "planner", "learner", "gateway", "robots", "admin")


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fleet]:
    with open_fleet(tmp_path_factory.mktemp("secure"), {"robot-9": ("robot-9",)}) as f:  # a second robot group
        f.spec_store()
        f.planner("w1")
        f.learner()
        f.robots(2, f.tmp / "robot-paths.jsonl")
        store_site(f)
        yield f


@pytest.fixture(scope="module")
def as_user(fleet: Fleet) -> Iterator[dict[str, zenoh.Session]]:
    """One session of the test per bus user."""
    with ExitStack() as stack:
        yield {u: stack.enter_context(fleet.client(u)) for u in USERS}


def reaches(session: zenoh.Session, key: str) -> bool:
    """Whether a query on ``key`` reaches its queryable (an error reply) or is refused (no reply)."""
    try:
        reply = call_raw(session, key, pack({}), timeout=5)
    except Unavailable:
        return False
    try:
        unpack(reply)
    except PrefleetError:
        return True
    raise AssertionError(f"an empty request on {key} was accepted")


def barrier(session: zenoh.Session) -> None:
    """Wait until the router has handled what ``session`` sent so far (a query's final reply)."""
    list(session.get(keys.learner(SITE, "session/list"), payload=pack({}), timeout=5))


def refuse(service: str, op: str, *allowed: str) -> list[tuple[str, str, bool]]:
    key = keys.store if service == "store" else keys.learner
    return [(key(SITE, op, user), user, user in allowed) for user in USERS]


STORE_WRITES = [
    *refuse("store", "spec/create", "gateway", "admin"),
    *refuse("store", "spec/update", "gateway", "learner", "admin"),
    *refuse("store", "spec/revert", "gateway", "admin"),
    *refuse("store", "fleet/put", "learner", "admin"),
    *refuse("store", "robots/put", "learner", "admin"),
    *refuse("store", "map/put", "gateway", "admin"),
    *refuse("store", "log/append", "learner", "admin"),
    *refuse("learner", "session/create", "gateway", "admin"),
    *refuse("learner", "session/answer", "gateway", "admin"),
    *refuse("learner", "session/accept", "gateway", "admin"),
    *refuse("learner", "session/correct", "gateway", "admin"),
    *refuse("learner", "session/modify", "gateway", "admin"),
    *refuse("learner", "session/proposal", "gateway", "admin"),
    *refuse("learner", "session/close", "gateway", "admin"),
    *refuse("learner", "robots/refresh", "gateway", "admin"),
    *refuse("learner", "robots/assign", "gateway", "admin"),
]


@pytest.mark.parametrize(
    ("key", "user", "allowed"), STORE_WRITES, ids=[f"{k.split('/', 3)[3]}-{u}" for k, u, _ in STORE_WRITES]
)
def test_only_the_writing_roles_reach_a_write(
    fleet: Fleet, as_user: dict[str, zenoh.Session], key: str, user: str, allowed: bool
) -> None:
    assert reaches(as_user[user], key) == allowed


@pytest.mark.parametrize("op", ["spec/create", "log/append", "fleet/put"])
def test_no_user_reaches_a_write_in_another_users_name(
    fleet: Fleet, as_user: dict[str, zenoh.Session], op: str
) -> None:
    for user in USERS:
        for other in USERS:
            if other != user:
                assert not reaches(as_user[user], keys.store(SITE, op, other)), (user, other)


def test_a_version_records_its_human_author_and_the_authenticated_caller(
    fleet: Fleet, as_user: dict[str, zenoh.Session]
) -> None:
    wh = fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
    create = st.SpecCreate(spec_id="authored", map_hash=wh.map_hash, geojson=wh.geojson, author="ann", message="m")
    v = BusClient(as_user["gateway"], SITE, 10, user="gateway")(ops.SPEC_CREATE, create)
    assert v.author == "ann via gateway"
    assert fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="authored")).author == "ann via gateway"


def test_a_forged_spec_version_with_a_valid_body_changes_nothing(
    fleet: Fleet, as_user: dict[str, zenoh.Session]
) -> None:
    before = fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
    forged = st.SpecUpdate(
        spec_id="wh",
        base_version=before.version,
        geojson=before.geojson,
        author="forger",
        message="all weights 0",
        weights=[0.0] * 8,
    )
    for user in ("planner", "robots", "spec_store"):
        for name in (user, "gateway", "learner"):  # in its own name, or posing as a writer
            with pytest.raises(Unavailable):
                BusClient(as_user[user], SITE, 5, user=name)(ops.SPEC_UPDATE, forged)
    after = fleet.call()(ops.SPEC_LIST, st.SpecList(spec_id="wh")).versions
    assert after[-1].version == before.version and after[-1].author == before.author


def test_no_client_connects_without_the_right_login_and_certificate(fleet: Fleet, tmp_path: Path) -> None:
    other, _ = security.ensure(tmp_path / "other", users=["planner"], router_hosts=("127.0.0.1",))
    mine, theirs = fleet.secrets.credentials("planner"), other.credentials("planner")
    endpoint = f"tls/127.0.0.1:{fleet.port}"

    def opens(**config: object) -> bool:
        conf = zenoh.Config()
        for path, value in {"mode": "client", "connect/endpoints": [endpoint], **config}.items():
            conf.insert_json5(path, json.dumps(value))
        try:
            zenoh.open(conf).close()  # type: ignore[no-untyped-call]
        except zenoh.ZError:
            return False
        return True

    tls = {"root_ca_certificate": str(mine.root_ca), "enable_mtls": True}
    cert = {"connect_certificate": str(mine.cert), "connect_private_key": str(mine.key)}
    login = {"user": mine.user, "password": mine.password}
    assert opens(**{"transport/link/tls": {**tls, **cert}, "transport/auth/usrpwd": login})  # the control
    assert not opens(**{"connect/endpoints": [f"tcp/127.0.0.1:{fleet.port}"]})  # no TLS
    assert not opens(**{"transport/link/tls": tls})  # TLS, no certificate, no login
    assert not opens(**{"transport/link/tls": tls, "transport/auth/usrpwd": login})  # login, no certificate
    assert not opens(**{"transport/link/tls": {**tls, **cert}})  # certificate, no login
    wrong = {**login, "password": theirs.password}
    assert not opens(**{"transport/link/tls": {**tls, **cert}, "transport/auth/usrpwd": wrong})
    foreign = {"connect_certificate": str(theirs.cert), "connect_private_key": str(theirs.key)}
    assert not opens(**{"transport/link/tls": {**tls, **foreign}, "transport/auth/usrpwd": login})
    with pytest.raises(zenoh.ZError):  # a fleet of its own CA does not trust this router either
        zenoh.open(client_config(fleet.port, SITE, credentials=theirs).zenoh_config())


PUTS = [
    (keys.robot_path(SITE, "robot-1"), "learner"),
    (keys.spec_version(SITE, "wh", 1), "spec_store"),
    (keys.learner_event(SITE, "session", "s1"), "learner"),
    (keys.learner_event(SITE, "robot", "robot-1"), "learner"),
    (keys.robot_status(SITE, "robot-8"), "robots"),  # one of its robots the robots process does not drive
]


@pytest.mark.parametrize(("key", "publisher"), PUTS, ids=[k.split("/", 3)[3] for k, _ in PUTS])
def test_only_the_publishing_role_is_delivered(
    fleet: Fleet, as_user: dict[str, zenoh.Session], key: str, publisher: str
) -> None:
    got: queue.Queue[bytes] = queue.Queue()
    sub = fleet.session.declare_subscriber(key, lambda s: got.put(s.payload.to_bytes()))
    barrier(fleet.session)  # the router knows the subscriber now
    try:
        for user in USERS:
            if user != publisher:
                as_user[user].put(key, b"forged by " + user.encode())
                barrier(as_user[user])
        as_user[publisher].put(key, b"genuine")
        assert got.get(timeout=10) == b"genuine"
        assert got.empty()
    finally:
        sub.undeclare()  # type: ignore[no-untyped-call]


def test_a_robots_user_receives_its_own_robots_paths_only(fleet: Fleet, as_user: dict[str, zenoh.Session]) -> None:
    got: queue.Queue[str] = queue.Queue()
    subs = [
        as_user["robots"].declare_subscriber(keys.robot_path(SITE, r), lambda s: got.put(str(s.key_expr)))
        for r in ("robot-9", "robot-2")
    ]
    barrier(as_user["robots"])
    try:
        as_user["learner"].put(keys.robot_path(SITE, "robot-9"), b"not yours")
        as_user["learner"].put(keys.robot_path(SITE, "robot-2"), b"yours")
        assert got.get(timeout=10) == keys.robot_path(SITE, "robot-2")
        barrier(as_user["learner"])
        assert got.empty()
    finally:
        for s in subs:
            s.undeclare()  # type: ignore[no-untyped-call]


def test_a_robots_user_reports_its_own_robots_status_only_and_only_the_gateway_hears_it(
    fleet: Fleet, as_user: dict[str, zenoh.Session]
) -> None:
    heard: dict[str, queue.Queue[str]] = {u: queue.Queue() for u in USERS if u != "admin"}

    def into(q: queue.Queue[str]) -> Callable[[zenoh.Sample], None]:
        return lambda s: q.put(f"{s.key_expr} {s.payload.to_bytes().decode(errors='replace')}")

    with fleet.client("robot-9") as other_group, fleet.client("robots") as listener:
        # a session's own puts reach its own subscribers without the router: robots listens apart
        listening = {**as_user, "robots": listener}
        subs = [listening[u].declare_subscriber(keys.robot_statuses_all(SITE), into(q)) for u, q in heard.items()]
        try:
            for u in heard:
                barrier(listening[u])
            as_user["robots"].put(keys.robot_status(SITE, "robot-9"), b"another group's robot")
            as_user["robots"].put(keys.robot_status(SITE, "robot-7"), b"its own")
            other_group.put(keys.robot_status(SITE, "robot-9"), b"its own")
            barrier(as_user["robots"])
            barrier(other_group)
            mine = {f"{keys.robot_status(SITE, r)} its own" for r in ("robot-7", "robot-9")}
            got: set[str] = set()
            while not mine <= got:
                got |= {m for m in [heard["gateway"].get(timeout=10)] if "/robot-1/" not in m and "/robot-2/" not in m}
            barrier(as_user["gateway"])
            got |= {m for m in iter_queue(heard["gateway"]) if "/robot-1/" not in m and "/robot-2/" not in m}
            assert got == mine  # the robots process reports robot-1 and robot-2 itself
            barrier(listener)
            leaked = {u: iter_queue(q) for u, q in heard.items() if u != "gateway"}
            assert not any(leaked.values()), leaked
        finally:
            for s in subs:
                s.undeclare()  # type: ignore[no-untyped-call]


def iter_queue(q: queue.Queue[str]) -> list[str]:
    out = []
    while not q.empty():
        out.append(q.get_nowait())
    return out


def test_only_planners_declare_planner_tokens_and_queryables(fleet: Fleet, as_user: dict[str, zenoh.Session]) -> None:
    asked: queue.Queue[str] = queue.Queue()
    declared = []
    for user in USERS:
        if user != "planner":
            worker = f"rogue-{user.replace('_', '-')}"
            s = as_user[user]
            declared.append(
                s.declare_queryable(keys.planner(SITE, worker, "plan"), lambda q: asked.put(str(q.key_expr)))
            )
            declared.append(s.liveliness().declare_token(keys.alive(SITE, "planner", worker)))
            other = "spec_store" if user == "learner" else "learner"  # a service that is not the user's
            declared.append(s.liveliness().declare_token(keys.alive(SITE, other, worker)))
            barrier(s)
    try:
        alive = sorted(
            keys.last_segment(str(r.ok.key_expr))
            for r in fleet.session.liveliness().get(keys.alive_any(SITE), timeout=5)
            if r.ok is not None
        )
        assert "w1" in alive and not [a for a in alive if a.startswith("rogue")], alive
        with WorkerPool(fleet.session, SITE, timeout_s=30) as pool:
            pool.wait_for_workers(1)
            assert pool.workers == ["w1"]
        assert not reaches(fleet.session, keys.planner(SITE, "rogue-gateway", "plan"))
        assert reaches(fleet.session, keys.planner(SITE, "w1", "plan"))
        assert asked.empty()
    finally:
        for d in reversed(declared):
            d.undeclare()


def test_only_spec_store_answers_on_its_queryables(fleet: Fleet, as_user: dict[str, zenoh.Session]) -> None:
    asked: queue.Queue[str] = queue.Queue()
    genuine = fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
    forged = pack(genuine.model_copy(update={"version": 99, "author": "forger"}).model_dump())

    def answer(q: zenoh.Query) -> None:
        asked.put(str(q.key_expr))
        q.reply(q.key_expr, forged)

    rogues = [as_user[u].declare_queryable(keys.store(SITE, "spec/get"), answer) for u in USERS if u != "spec_store"]
    try:
        for u in USERS:
            barrier(as_user[u])
        for _ in range(10):
            got = fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="wh"))
            assert got.author == "t via admin" and got.version == 1
        assert asked.empty()
    finally:
        for r in rogues:
            r.undeclare()  # type: ignore[no-untyped-call]
