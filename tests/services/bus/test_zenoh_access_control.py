"""What prefleet's access rules rely on in Zenoh itself, on loopback with an in-process router.

Each test sets up a router with hand-written rules for test users and checks one behaviour:
a queryable without ``reply`` permission is never heard, delivery needs egress rules, a rule
covers only keys its expression includes, a subject needs both login and certificate name, and
two routers of one secrets folder pass each other what their rules allow, and only that.
"""

from __future__ import annotations

import json
import queue
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from typing import Any

import pytest
import zenoh

from services.bus import acl, security
from services.bus.config import BusConfig, RouterAuth, client_config
from shared import keys
from tests.ports import free_port

USERS = ("alice", "bob", "carol")


@pytest.fixture(scope="module")
def secrets(tmp_path_factory: pytest.TempPathFactory) -> security.Secrets:
    return security.ensure(
        tmp_path_factory.mktemp("s"), users=[*USERS, *acl.SERVICE_USERS, "robots"], router_hosts=("127.0.0.1",)
    )[0]


def rule(rid: str, messages: Sequence[str], key_exprs: Sequence[str], flow: str = "ingress") -> dict[str, Any]:
    return {"id": rid, "permission": "allow", "flows": [flow], "messages": list(messages), "key_exprs": list(key_exprs)}


@contextmanager
def bus(
    secrets: security.Secrets,
    rules: list[dict[str, Any]],
    grants: dict[str, list[str]],
    subjects: list[dict[str, Any]] | None = None,
) -> Iterator[dict[str, zenoh.Session]]:
    """A router with ``rules`` granted to users (``grants``: user -> rule ids) and a session per user."""
    subjects = subjects or [{"id": u, "usernames": [u], "cert_common_names": [u]} for u in USERS]
    policies = [{"id": f"p-{u}", "rules": ids, "subjects": [u]} for u, ids in grants.items()]
    conf = {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
    port = free_port()
    router = BusConfig(
        mode="router",
        connect=(),
        listen=(f"tls/127.0.0.1:{port}",),
        credentials=secrets.credentials("router"),
        router_auth=RouterAuth(secrets.dictionary, json.dumps(conf)),
    )
    with ExitStack() as stack:
        stack.enter_context(zenoh.open(router.zenoh_config()))
        yield {
            u: stack.enter_context(zenoh.open(client_config(port, credentials=secrets.credentials(u)).zenoh_config()))
            for u in USERS
        }


def settle(session: zenoh.Session) -> None:
    """The router has handled what ``session`` sent so far (a query's final reply comes after)."""
    list(session.get("t/settle", timeout=5))


def test_a_queryable_without_reply_permission_is_never_heard(secrets: security.Secrets) -> None:
    rules = [
        rule("serve", ["declare_queryable", "reply"], ["t/q/**"]),
        rule("declare-only", ["declare_queryable"], ["t/q/**"]),
        rule("ask", ["query"], ["t/q/**"]),
        rule("get-queries", ["query"], ["t/q/**"], "egress"),
        rule("get-replies", ["reply"], ["t/q/**"], "egress"),
    ]
    grants = {
        "alice": ["serve", "get-queries"],
        "bob": ["declare-only", "get-queries"],
        "carol": ["ask", "get-replies"],
    }
    with bus(secrets, rules, grants) as s:
        alice = s["alice"].declare_queryable("t/q/x", lambda q: q.reply(q.key_expr, b"alice"))
        bob = s["bob"].declare_queryable("t/q/x", lambda q: q.reply(q.key_expr, b"bob"))
        settle(s["alice"])
        settle(s["bob"])
        replies = [r.ok.payload.to_bytes() for r in s["carol"].get("t/q/x", timeout=5) if r.ok is not None]
        assert replies == [b"alice"]
        alice.undeclare()  # type: ignore[no-untyped-call]
        bob.undeclare()  # type: ignore[no-untyped-call]


@pytest.mark.parametrize("egress", [True, False])
def test_delivery_needs_an_egress_rule(secrets: security.Secrets, egress: bool) -> None:
    rules = [rule("pub", ["put"], ["t/**"]), rule("sub", ["declare_subscriber"], ["t/**"])]
    rules.append(rule("recv", ["put"], ["t/**"], "egress"))
    grants = {"alice": ["pub"], "bob": ["sub", *(["recv"] if egress else [])]}
    with bus(secrets, rules, grants) as s:
        got: queue.Queue[bytes] = queue.Queue()
        sub = s["bob"].declare_subscriber("t/a", lambda x: got.put(x.payload.to_bytes()))
        settle(s["bob"])
        s["alice"].put("t/a", b"1")
        settle(s["alice"])
        if egress:
            assert got.get(timeout=5) == b"1"
        else:
            s["alice"].put("t/a", b"2")  # give it every chance: nothing arrives
            settle(s["alice"])
            assert got.empty()
        sub.undeclare()  # type: ignore[no-untyped-call]


def test_a_rule_covers_only_keys_its_expression_includes(secrets: security.Secrets) -> None:
    rules = [
        rule("sub", ["declare_subscriber"], ["t/alive/**"]),
        rule("recv", ["put"], ["t/**"], "egress"),
        rule("pub", ["put"], ["t/**"]),
    ]
    with bus(secrets, rules, {"alice": ["pub"], "bob": ["sub", "recv"], "carol": ["sub", "recv"]}) as s:
        wide: queue.Queue[str] = queue.Queue()
        narrow: queue.Queue[str] = queue.Queue()
        subs = [
            s["carol"].declare_subscriber("t/**", lambda x: wide.put(str(x.key_expr))),  # wider than the rule
            s["bob"].declare_subscriber("t/alive/a", lambda x: narrow.put(str(x.key_expr))),
        ]
        settle(s["bob"])
        settle(s["carol"])
        s["alice"].put("t/alive/a", b"1")
        assert narrow.get(timeout=5) == "t/alive/a"
        settle(s["alice"])
        assert wide.empty()
        for sub in subs:
            sub.undeclare()  # type: ignore[no-untyped-call]


def test_a_subject_needs_both_the_login_and_the_certificate_name(secrets: security.Secrets) -> None:
    # alice's subject names bob's certificate: her own login with her own certificate matches nothing
    subjects = [
        {"id": "alice", "usernames": ["alice"], "cert_common_names": ["bob"]},
        {"id": "bob", "usernames": ["bob"], "cert_common_names": ["bob"]},
        {"id": "carol", "usernames": ["carol"], "cert_common_names": ["carol"]},
    ]
    rules = [rule("pub", ["put"], ["t/**"]), rule("sub", ["declare_subscriber"], ["t/**"])]
    rules.append(rule("recv", ["put"], ["t/**"], "egress"))
    with bus(secrets, rules, {"alice": ["pub"], "bob": ["pub"], "carol": ["sub", "recv"]}, subjects) as s:
        got: queue.Queue[bytes] = queue.Queue()
        sub = s["carol"].declare_subscriber("t/a", lambda x: got.put(x.payload.to_bytes()))
        settle(s["carol"])
        s["alice"].put("t/a", b"alice")
        settle(s["alice"])
        s["bob"].put("t/a", b"bob")
        assert got.get(timeout=5) == b"bob"
        assert got.empty()
        sub.undeclare()  # type: ignore[no-untyped-call]


def test_two_routers_pass_each_other_what_the_rules_allow_only(secrets: security.Secrets) -> None:
    site = "s"
    auth = secrets.router_auth(site, {"robots": ["robot-1"]})
    first, second = free_port(), free_port()

    def router(listen: int, connect: tuple[str, ...]) -> zenoh.Config:
        return BusConfig(
            site=site,
            mode="router",
            connect=connect,
            listen=(f"tls/127.0.0.1:{listen}",),
            credentials=secrets.credentials("router"),
            router_auth=auth,
        ).zenoh_config()

    def client(port: int, user: str) -> zenoh.Config:
        return client_config(port, site, credentials=secrets.credentials(user)).zenoh_config()

    key = keys.robot_path(site, "robot-1")
    with ExitStack() as stack:
        stack.enter_context(zenoh.open(router(first, ())))
        stack.enter_context(zenoh.open(router(second, (f"tls/127.0.0.1:{first}",))))
        learner, planner = (stack.enter_context(zenoh.open(client(first, u))) for u in ("learner", "planner"))
        robots = stack.enter_context(zenoh.open(client(second, "robots")))
        got: queue.Queue[bytes] = queue.Queue()
        sub = robots.declare_subscriber(key, lambda x: got.put(x.payload.to_bytes()))
        stack.callback(sub.undeclare)
        settle(robots)
        planner.put(key, b"forged")
        settle(planner)
        for _ in range(50):  # the routers may still be exchanging their tables: retry the genuine one
            learner.put(key, b"genuine")
            try:
                assert got.get(timeout=0.2) == b"genuine"
                break
            except queue.Empty:
                continue
        else:
            raise AssertionError("the learner's path never crossed to the second router")
        assert b"forged" not in list(got.queue)
