"""Access rules: deny by default, every operation has its callers, robots see their own paths only."""

from __future__ import annotations

import pytest
import zenoh

from services.bus import acl, rpc
from shared import keys
from shared.contracts.ops import op_named
from shared.errors import InvalidInput

SITE = "site-a"


def keys_of(user: str, message: str, flow: str, groups: dict[str, list[str]] | None = None) -> set[str]:
    table = acl.grants(SITE, groups or {"robots": ["robot-1"]})
    return {k for g in table[user] if g.flow == flow and message in g.messages for k in g.key_exprs}


def asks(user: str, key: str) -> bool:
    return any(zenoh.KeyExpr(a).includes(zenoh.KeyExpr(key)) for a in keys_of(user, "query", acl.INGRESS))


def test_every_store_and_learner_operation_has_a_caller_besides_admin() -> None:
    callers = ("planner", "learner", "gateway")
    missing = [
        f"{service}/{op.name}"
        for service, names in (("store", keys.STORE_OPS), ("learner", keys.LEARNER_OPS))
        for op in (op_named(service, n) for n in names)  # type: ignore[arg-type]
        if not any(
            asks(u, rpc.key_of(SITE, op, subject={"caller": u, None: None}.get(op.subject, "r1"))) for u in callers
        )
    ]
    assert not missing


def test_a_user_may_call_a_write_in_its_own_name_only() -> None:
    table = acl.grants(SITE, {"robots": ["robot-1"]})
    for user in table:
        if user == "router":
            continue
        for name in keys.STORE_OPS:
            if op_named("store", name).writes:
                assert not any(asks(user, keys.store(SITE, name, other)) for other in table if other != user)
        for name in keys.LEARNER_OPS:
            if op_named("learner", name).writes:
                assert not any(asks(user, keys.learner(SITE, name, other)) for other in table if other != user)
    assert asks("gateway", keys.store(SITE, "spec/create", "gateway"))
    assert not asks("gateway", keys.store(SITE, "fleet/put", "gateway"))  # only the learner writes the fleet
    assert asks("learner", keys.store(SITE, "fleet/put", "learner"))


def test_a_robots_user_asks_for_its_own_robots_current_paths_only() -> None:
    groups = {"dock-robots": ["robot-1", "robot-2"]}
    asked = keys_of("dock-robots", "query", acl.INGRESS, groups)
    assert asked == {keys.learner(SITE, "robots/current", r) for r in ("robot-1", "robot-2")}


def test_the_learner_and_the_gateway_may_ask_every_planner_operation_of_any_worker() -> None:
    for user in ("learner", "gateway"):
        asked = keys_of(user, "query", acl.INGRESS)
        for op in keys.PLANNER_OPS:  # plan, constraints, evaluate, entropy, snap, cost-map
            key = zenoh.KeyExpr(keys.planner(SITE, "w-1", op))
            assert any(zenoh.KeyExpr(a).includes(key) for a in asked), (user, op)


def test_only_one_role_serves_each_queryable_and_receives_its_queries() -> None:
    serves = {u: keys_of(u, "declare_queryable", acl.INGRESS) for u in acl.grants(SITE, {"robots": ["r1"]})}
    assert serves["spec_store"] == {keys.store_all(SITE)}
    assert serves["planner"] == {keys.planner_all(SITE)}
    assert serves["learner"] == {keys.learner_all(SITE)}
    assert not any(serves[u] for u in ("gateway", "admin", "robots"))
    for user in ("spec_store", "planner", "learner"):
        assert keys_of(user, "reply", acl.INGRESS) == serves[user] == keys_of(user, "query", acl.EGRESS)


def test_a_robots_user_subscribes_to_and_receives_its_robots_only() -> None:
    groups = {"dock-robots": ["robot-1", "robot-2"], "robot-7": ["robot-7"]}
    for user, robots in groups.items():
        mine = {keys.robot_path(SITE, r) for r in robots}
        assert keys_of(user, "declare_subscriber", acl.INGRESS, groups) == mine
        assert keys_of(user, "put", acl.EGRESS, groups) == mine
        assert keys_of(user, "put", acl.INGRESS, groups) == {keys.robot_status(SITE, r) for r in robots}


def test_robots_report_their_own_status_and_only_the_gateway_and_admin_receive_it() -> None:
    groups = {"dock-robots": ["robot-1", "robot-2"], "robot-7": ["robot-7"]}
    table = acl.grants(SITE, groups)
    status = zenoh.KeyExpr(keys.robot_status(SITE, "robot-7"))

    def covers(user: str, message: str, flow: str) -> bool:
        return any(zenoh.KeyExpr(k).includes(status) for k in keys_of(user, message, flow, groups))

    publishers = {u for u in table if covers(u, "put", acl.INGRESS)}
    assert publishers == {"robot-7", "router"}  # not dock-robots: another group's robot
    for message, flow in (("declare_subscriber", acl.INGRESS), ("put", acl.EGRESS)):
        assert {u for u in table if covers(u, message, flow)} == {"gateway", "admin", "router"}


def test_only_the_learner_publishes_robot_paths_and_only_spec_store_announces_versions() -> None:
    table = acl.grants(SITE, {"robots": ["robot-1"]})
    paths = {u for u in table if keys.robot_paths_all(SITE) in keys_of(u, "put", acl.INGRESS)}
    announce = {u for u in table if keys.spec_versions_all(SITE) in keys_of(u, "put", acl.INGRESS)}
    assert paths == {"learner"} and announce == {"spec_store"}  # (peer routers: the whole site)


def test_the_configuration_denies_by_default_and_refers_to_what_it_defines() -> None:
    conf = acl.access_control(SITE, {"robots": ["robot-1"]})
    assert conf["enabled"] is True and conf["default_permission"] == "deny"
    rule_ids = [r["id"] for r in conf["rules"]]
    subject_ids = [s["id"] for s in conf["subjects"]]
    assert len(set(rule_ids)) == len(rule_ids) and len(set(subject_ids)) == len(subject_ids)
    for p in conf["policies"]:
        assert set(p["rules"]) <= set(rule_ids) and set(p["subjects"]) <= set(subject_ids)
    assert all(r["permission"] == "allow" and set(r["messages"]) <= set(acl.ALL_MESSAGES) for r in conf["rules"])
    assert all(s.get("usernames", [s["id"]]) == s["cert_common_names"] == [s["id"]] for s in conf["subjects"])
    assert [s["id"] for s in conf["subjects"] if "usernames" not in s] == ["router"]


@pytest.mark.parametrize(("groups", "field"), [({"learner": ["r1"]}, "robot group"), ({"robots": []}, "robot group")])
def test_bad_robot_groups_are_refused(groups: dict[str, list[str]], field: str) -> None:
    with pytest.raises(InvalidInput, match=field):
        acl.access_control(SITE, groups)


def test_planners_read_robot_types_styles_and_only_the_gateway_writes_them() -> None:
    assert asks("planner", keys.store(SITE, "style/get"))  # to build a robot type's lattice
    assert not asks("planner", keys.store(SITE, "style/put", "planner"))
    assert not asks("learner", keys.store(SITE, "style/put", "learner"))
    assert asks("gateway", keys.store(SITE, "style/put", "gateway"))
    assert asks("gateway", keys.planner(SITE, "w1", "learn-style"))  # learning runs on a worker


def test_a_robots_user_declares_and_watches_its_own_robots_process_tokens_and_nothing_wider() -> None:
    groups = {"dock-robots": ["robot-1", "robot-2"]}
    mine = {k for r in groups["dock-robots"] for k in (keys.alive(SITE, "robots", r), keys.robot_instances(SITE, r))}
    assert keys_of("dock-robots", "liveliness_token", acl.INGRESS, groups) == mine
    watched = mine | {keys.alive_all(SITE, "learner")}
    for message, flow in (("declare_liveliness_subscriber", acl.INGRESS), ("liveliness_query", acl.INGRESS)):
        assert keys_of("dock-robots", message, flow, groups) == watched
    assert keys_of("dock-robots", "liveliness_token", acl.EGRESS, groups) == watched
    one = zenoh.KeyExpr(keys.robot_instance(SITE, "robot-1", "0a1b"))
    assert any(zenoh.KeyExpr(k).includes(one) for k in mine)
    other = zenoh.KeyExpr(keys.robot_instance(SITE, "robot-3", "0a1b"))
    assert not any(zenoh.KeyExpr(k).intersects(other) for k in watched)
