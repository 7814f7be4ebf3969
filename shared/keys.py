"""Every key expression prefleet uses on the bus, in one place.

Layout: ``prefleet/@v1/<site>/<area>/<id...>/<varying part>``. Ids get their own segment,
the varying part comes last, no key starts with ``@``, and nothing here is a DELETE target.

=============================================  ===============================================
key                                            what
=============================================  ===============================================
``prefleet/@v1/<site>/store/<op>``             spec_store request/reply (queryable)
``prefleet/@v1/<site>/store/<op>/by/<user>``   a write, called by bus user ``<user>``
``prefleet/@v1/<site>/spec/<spec_id>/<ver>``   a new spec version was written (publication)
``prefleet/@v1/<site>/planner/<worker>/<op>``  one planner worker's operations (queryable)
``prefleet/@v1/<site>/learner/<op>``           learner request/reply (queryable)
``.../learner/<op>/by/<user>``                 a learner write, called by bus user ``<user>``
``.../learner/robots/current/<robot>``         the path a robot should drive now (queryable)
``prefleet/@v1/<site>/alive/<service>/<id>``   liveliness token of a service instance
``.../alive/robots/<robot>``                   the robot is driven (by the one process that won it)
``.../alive/robots/<robot>/<instance>``        one process for the robot, driving it or waiting to
``prefleet/@v1/<site>/robots/<robot>/path``    a robot's current best path (publication)
``prefleet/@v1/<site>/robots/<robot>/status``  where a robot is, what it drives (its publication)
``prefleet/@v1/<site>/events/<kind>/<id>``     a session or robot changed (publication, for push)
=============================================  ===============================================

A write carries its caller in its key: the router's access rules let each bus user call only
keys ending in its own name, so the name a server reads from the key is authenticated
(Zenoh does not tell a queryable who sent a query, but it checks every key against the
sender's login). A server declares its queryable with :data:`ANY` in that place.
"""

from __future__ import annotations

import re

from shared.contracts.common import ID_CHARS
from shared.contracts.ops import Service, op_named, op_names
from shared.errors import InvalidInput

ROOT = "prefleet/@v1"
ANY = "*"  # in place of a subject: the queryable that serves every caller (or robot)
_ID = re.compile(ID_CHARS)  # matched whole (fullmatch): the contracts' Id, no trailing newline

STORE_OPS = op_names("store")
PLANNER_OPS = op_names("planner")
LEARNER_OPS = op_names("learner")
EVENT_KINDS = ("session", "robot")


def check_id(field: str, value: str) -> str:
    """Ids are 1-64 characters of letters, digits, ``_ . -``, starting with a letter or digit."""
    if not isinstance(value, str) or not _ID.fullmatch(value):
        raise InvalidInput(field, "an id of 1-64 letters, digits, '_', '.', '-' starting with a letter or digit", value)
    return value


def _site(site: str) -> str:
    return f"{ROOT}/{check_id('site', site)}"


def with_subject(key: str, service: Service, op: str, subject: str | None) -> str:
    """``key`` of ``op`` with its subject: ``/by/<caller>`` for a write, ``/<id>`` for a keyed read."""
    kind = op_named(service, op).subject
    if kind is None:
        if subject is not None:
            raise InvalidInput("subject", f"none for {op}", subject)
        return key
    if subject is None:
        raise InvalidInput(kind, f"the {kind} of {op} (the last segment of its key)")
    segment = ANY if subject == ANY else check_id(kind, subject)
    return f"{key}/by/{segment}" if kind == "caller" else f"{key}/{segment}"


def store(site: str, op: str, subject: str | None = None) -> str:
    """A spec_store operation; ``subject``: the calling bus user of a write."""
    if op not in STORE_OPS:
        raise InvalidInput("op", "one of " + ", ".join(STORE_OPS), op)
    return with_subject(f"{_site(site)}/store/{op}", "store", op, subject)


def site_all(site: str) -> str:
    """Every key of one site (the access rules of the administrator and of peer routers)."""
    return f"{_site(site)}/**"


def store_all(site: str) -> str:
    return f"{_site(site)}/store/**"


def spec_version(site: str, spec_id: str, version: int) -> str:
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise InvalidInput("version", "a version number >= 1", version)
    return f"{_site(site)}/spec/{check_id('spec_id', spec_id)}/{version}"


def spec_versions_all(site: str) -> str:
    return f"{_site(site)}/spec/*/*"


def planner(site: str, worker_id: str, op: str) -> str:
    if op not in PLANNER_OPS:
        raise InvalidInput("op", "one of " + ", ".join(PLANNER_OPS), op)
    return f"{_site(site)}/planner/{check_id('worker_id', worker_id)}/{op}"


def planner_all(site: str) -> str:
    """Every operation of every planner worker of the site."""
    return f"{_site(site)}/planner/*/*"


def learner(site: str, op: str, subject: str | None = None) -> str:
    """A learner operation; ``subject``: the calling bus user of a write, the robot of robots/current."""
    if op not in LEARNER_OPS:
        raise InvalidInput("op", "one of " + ", ".join(LEARNER_OPS), op)
    return with_subject(f"{_site(site)}/learner/{op}", "learner", op, subject)


def learner_all(site: str) -> str:
    return f"{_site(site)}/learner/**"


def alive(site: str, service: str, instance: str) -> str:
    return f"{_site(site)}/alive/{check_id('service', service)}/{check_id('instance', instance)}"


def alive_all(site: str, service: str) -> str:
    return f"{_site(site)}/alive/{check_id('service', service)}/*"


def robot_instance(site: str, robot_id: str, instance: str) -> str:
    """The token one ``prefleet robots`` process (``instance``) holds for ``robot_id`` while it
    drives the robot or waits to: the processes of one robot elect its driver from these."""
    return f"{alive(site, 'robots', robot_id)}/{check_id('instance', instance)}"


def robot_instances(site: str, robot_id: str) -> str:
    """The tokens of every process for ``robot_id`` (:func:`robot_instance`)."""
    return f"{alive(site, 'robots', robot_id)}/*"


def alive_service(key: str) -> str:
    """The service of a liveliness token's key (``robots`` also for a robot process's token)."""
    parts = str(key).split("/")
    if len(parts) < 5 or parts[3] != "alive":
        raise InvalidInput("key", f"a liveliness key {ROOT}/<site>/alive/<service>/<id>", key)
    return parts[4]


STYLE_JOB = "style-job"  # the "service" of the token a style job's caller holds while it waits


def style_job(site: str, owner: str) -> str:
    """The liveliness token of one style learning request's caller: held while it waits for the
    answer; a worker learning for it stops once the token is gone (the caller stopped or died)."""
    return alive(site, STYLE_JOB, owner)


def alive_any(site: str) -> str:
    """The liveliness tokens of every service instance of the site."""
    return f"{_site(site)}/alive/**"


def robot_path(site: str, robot_id: str) -> str:
    return f"{_site(site)}/robots/{check_id('robot_id', robot_id)}/path"


def robot_paths_all(site: str) -> str:
    return f"{_site(site)}/robots/*/path"


def robot_status(site: str, robot_id: str) -> str:
    """A robot's status reports (:class:`~shared.contracts.events.RobotStatus`), put by the robot."""
    return f"{_site(site)}/robots/{check_id('robot_id', robot_id)}/status"


def robot_statuses_all(site: str) -> str:
    return f"{_site(site)}/robots/*/status"


def learner_event(site: str, kind: str, topic: str) -> str:
    """A change notice: ``kind`` session (topic: session id) or robot (topic: robot id)."""
    if kind not in EVENT_KINDS:
        raise InvalidInput("kind", "one of " + ", ".join(EVENT_KINDS), kind)
    return f"{_site(site)}/events/{kind}/{check_id('topic', topic)}"


def learner_events_all(site: str, kind: str | None = None) -> str:
    """Every change notice of the site, or of one ``kind`` (session or robot)."""
    if kind is None:
        return f"{_site(site)}/events/*/*"
    if kind not in EVENT_KINDS:
        raise InvalidInput("kind", "one of " + ", ".join(EVENT_KINDS), kind)
    return f"{_site(site)}/events/{kind}/*"


def last_segment(key: str, from_end: int = 1) -> str:
    """The ``from_end``-th segment from the end of a key (1 = last)."""
    parts = str(key).split("/")
    if len(parts) < from_end:
        raise InvalidInput("key", f"a key with at least {from_end} segments", key)
    return parts[-from_end]
