"""Access control of the bus: which bus user may send and receive what, as Zenoh rules.

The router enforces these rules (Zenoh's ``access_control`` with ``default_permission:
deny``): a message no rule allows is dropped without an error to its sender. *Ingress* rules
say what a user may send (put, declare a subscriber or queryable, query, reply, declare a
liveliness token or ask for tokens); *egress* rules say what the router may deliver to it
(the puts it subscribed to, the queries for its queryables, the replies to its queries, the
liveliness tokens it watches). A user is matched by its password login *and* the common name
of its client certificate, both the user name (a peer router by its certificate only).

Users are roles, one per kind of service, plus one user per group of robots:

============  ==================================================================================
user          may
============  ==================================================================================
spec_store    serve ``store/**``; announce spec versions (``spec/*/*``)
planner       serve ``planner/*/*``; read maps, spec versions and robot types' styles; watch spec announcements
              and the tokens of style jobs' callers
learner       serve ``learner/**``; read the store, append to session logs, write spec versions
              (accepted sessions), the fleet document and robots' last paths; ask planners;
              publish robot paths and change notices
gateway       ask the store (maps, specs; not session logs, not the fleet document, which only
              the learner writes), the learner and planners; watch change notices, spec
              announcements and liveliness; hold a token per style job it waits for
robots group  receive the paths of its own robots and ask for their current paths; declare and
              watch its own robots' tokens (``alive/robots/<robot>`` and each process's
              ``alive/robots/<robot>/<instance>``: the processes of a robot elect its driver);
              watch the learner's token (to ask again when it comes back); nothing else
admin         ask every queryable, watch everything; never serve, announce or publish
router        a peer router: everything of the site, both ways (each router filters its clients)
============  ==================================================================================

A write's key ends in ``by/<caller>`` (:mod:`shared.keys`) and each user may call only the
writes that end in its own name, so a server reads an authenticated caller from the key and
spec_store records it as the author. Every service user may declare its own liveliness token
(``alive/<its service>/*``), a robots group only its own robots' (``alive/robots/<robot>`` and
``alive/robots/<robot>/*``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from shared import keys
from shared.contracts.ops import Service, op_named
from shared.errors import InvalidInput

SERVICE_USERS = ("spec_store", "planner", "learner", "gateway", "admin", "router")
INGRESS, EGRESS = "ingress", "egress"
ALL_MESSAGES = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)
# spec_store operations each caller may ask; every other caller's query is dropped by the router
PLANNER_STORE_OPS = ("map/get", "spec/get", "style/get")
LEARNER_STORE_OPS = (
    "map/get",
    "spec/get",
    "spec/update",
    "log/append",
    "log/read",
    "log/sessions",
    "fleet/get",
    "fleet/put",
    "robots/put",
    "robots/get",
)
GATEWAY_STORE_OPS = tuple(  # not session logs, not the fleet document or robots' paths (the learner's)
    op for op in keys.STORE_OPS if not op.startswith(("log/", "robots/")) and op != "fleet/put"
)


def calls(site: str, service: Service, names: Iterable[str], user: str) -> list[str]:
    """The keys of operations ``names`` as ``user`` calls them: a write by its own name only."""
    out = []
    for name in names:
        op = op_named(service, name)
        key = keys.store if service == "store" else keys.learner
        subject = user if op.writes else (keys.ANY if op.subject else None)
        out.append(key(site, name, subject))
    return out


@dataclass(frozen=True)
class Grant:
    """One rule: ``messages`` in direction ``flow`` on keys included in one of ``key_exprs``."""

    flow: str
    messages: tuple[str, ...]
    key_exprs: tuple[str, ...]


def _in(messages: Sequence[str], key_exprs: Iterable[str]) -> Grant:
    return Grant(INGRESS, tuple(messages), tuple(key_exprs))


def _out(messages: Sequence[str], key_exprs: Iterable[str]) -> Grant:
    return Grant(EGRESS, tuple(messages), tuple(key_exprs))


def _serve(key_exprs: Sequence[str]) -> list[Grant]:
    """Declare queryables on ``key_exprs``, receive their queries, reply."""
    return [_in(("declare_queryable", "reply"), key_exprs), _out(("query",), key_exprs)]


def _ask(key_exprs: Sequence[str]) -> list[Grant]:
    """Query ``key_exprs`` and receive the replies."""
    return [_in(("query",), key_exprs), _out(("reply",), key_exprs)]


def _watch(key_exprs: Sequence[str]) -> list[Grant]:
    """Subscribe to ``key_exprs`` and receive their publications."""
    return [_in(("declare_subscriber",), key_exprs), _out(("put",), key_exprs)]


def _watch_alive(key_expr: str) -> list[Grant]:
    return [
        _in(("declare_liveliness_subscriber", "liveliness_query"), (key_expr,)),
        _out(("liveliness_token",), (key_expr,)),
    ]


def _token(site: str, service: str) -> Grant:
    return _in(("liveliness_token",), (keys.alive_all(site, service),))


def grants(site: str, robot_groups: Mapping[str, Sequence[str]]) -> dict[str, list[Grant]]:
    """Every user's grants on ``site``; ``robot_groups`` maps a robots user to its robot ids."""
    plans = keys.planner_all(site)
    announcements, notices = keys.spec_versions_all(site), keys.learner_events_all(site)
    table: dict[str, list[Grant]] = {
        "spec_store": [*_serve([keys.store_all(site)]), _in(("put",), (announcements,)), _token(site, "spec_store")],
        "planner": [
            *_serve([plans]),
            *_ask(calls(site, "store", PLANNER_STORE_OPS, "planner")),
            *_watch([announcements]),  # to build announced versions before anyone asks
            *_watch_alive(keys.alive_all(site, keys.STYLE_JOB)),  # to stop learning for a caller gone
            _token(site, "planner"),
        ],
        "learner": [
            *_serve([keys.learner_all(site)]),
            *_ask([*calls(site, "store", LEARNER_STORE_OPS, "learner"), plans]),
            *_watch_alive(keys.alive_all(site, "planner")),
            *_watch([announcements]),
            _in(("put",), (keys.robot_paths_all(site), notices)),
            _token(site, "learner"),
        ],
        "gateway": [
            *_ask(
                [
                    *calls(site, "store", GATEWAY_STORE_OPS, "gateway"),
                    *calls(site, "learner", keys.LEARNER_OPS, "gateway"),
                    plans,
                ]
            ),
            *_watch_alive(keys.alive_any(site)),
            *_watch([notices, announcements, keys.robot_statuses_all(site)]),
            _token(site, "gateway"),
            _token(site, keys.STYLE_JOB),
        ],
        "admin": [
            *_ask(
                [
                    *calls(site, "store", keys.STORE_OPS, "admin"),
                    *calls(site, "learner", keys.LEARNER_OPS, "admin"),
                    plans,
                ]
            ),
            *_watch_alive(keys.alive_any(site)),
            *_watch([keys.site_all(site)]),
        ],
        "router": [_in(ALL_MESSAGES, (keys.site_all(site),)), _out(ALL_MESSAGES, (keys.site_all(site),))],
    }
    for user, robots in robot_groups.items():
        if user in table:
            raise InvalidInput("robot group", "a name other than " + ", ".join(SERVICE_USERS), user)
        if not robots:
            raise InvalidInput(f"robot group {user}", "at least one robot id", list(robots))
        # its robots' tokens: driven (alive/robots/<robot>) and each process's (alive/robots/<robot>/*)
        tokens = [k for r in robots for k in (keys.alive(site, "robots", r), keys.robot_instances(site, r))]
        table[keys.check_id("robot group", user)] = [
            *_watch([keys.robot_path(site, r) for r in robots]),
            *_ask([keys.learner(site, "robots/current", r) for r in robots]),
            _in(("put",), [keys.robot_status(site, r) for r in robots]),
            _in(("liveliness_token",), tokens),
            *[g for t in (*tokens, keys.alive_all(site, "learner")) for g in _watch_alive(t)],
        ]
    return table


def access_control(site: str, robot_groups: Mapping[str, Sequence[str]]) -> dict[str, Any]:
    """The router's ``access_control`` configuration: deny by default, allow the grants."""
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for user, user_grants in grants(site, robot_groups).items():
        ids = []
        for n, g in enumerate(user_grants, 1):
            ids.append(f"{user}-{n}")
            rules.append(
                {
                    "id": ids[-1],
                    "permission": "allow",
                    "flows": [g.flow],
                    "messages": list(g.messages),
                    "key_exprs": list(g.key_exprs),
                }
            )
        # Between two routers only the listening one checks the other's login, so a peer router
        # is known by its certificate alone (mutual TLS: both sides see the other's certificate).
        login = {} if user == "router" else {"usernames": [user]}
        subjects.append({"id": user, **login, "cert_common_names": [user]})
        policies.append({"id": f"{user}-policy", "rules": ids, "subjects": [user]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
