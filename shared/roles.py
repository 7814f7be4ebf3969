"""Who may do what: the roles and the actions each may take (the one list).

The gateway checks these on every HTTP route, ``GET /whoami`` tells a caller its actions,
and the operator terminal shows only the controls of those actions.
"""

from __future__ import annotations

from typing import Literal, get_args

from shared.errors import Forbidden

Role = Literal["admin", "fleet-manager", "operator", "viewer"]
ROLES: tuple[Role, ...] = get_args(Role)

ACTIONS: dict[str, tuple[Role, ...]] = {
    "read": ROLES,
    "map.write": ("admin", "fleet-manager"),
    "spec.write": ("admin", "fleet-manager"),
    "fleet.assign": ("admin", "fleet-manager"),
    "style.write": ("admin", "fleet-manager"),
    "session.accept": ("admin", "fleet-manager"),
    "plan": ("admin", "fleet-manager", "operator"),
    "session.create": ("admin", "fleet-manager", "operator"),
    "session.answer": ("admin", "operator"),
    "session.modify": ("admin", "fleet-manager", "operator"),
    "session.close": ("admin", "fleet-manager", "operator"),
}
DESCRIPTIONS = {
    "read": "see maps, specifications, sessions, robots",
    "map.write": "upload and import maps",
    "spec.write": "create and edit specifications",
    "fleet.assign": "assign robots to tasks",
    "style.write": "store robot types' driving styles",
    "session.accept": "accept a session's revised specification",
    "plan": "plan paths",
    "session.create": "start learning sessions",
    "session.answer": "answer queries",
    "session.modify": "change a session's specification mid-session",
    "session.close": "close learning sessions without accepting them",
}


def may(role: str, action: str) -> bool:
    """Whether ``role`` may take ``action`` (an unknown role or action: no)."""
    return role in ACTIONS.get(action, ())


def actions_of(role: str) -> list[str]:
    """The actions ``role`` may take, in :data:`ACTIONS` order (what ``GET /whoami`` reports)."""
    return [a for a, roles in ACTIONS.items() if role in roles]


def require(role: str | None, action: str) -> None:
    """Refuse ``role`` (the person's, as the gateway passed it; None: not given) unless it may take
    ``action``: the check a service repeats behind the gateway's, so a bus caller that forgets or
    forges nothing but leaves the role out is refused too."""
    if role is None or not may(role, action):
        raise Forbidden(role or "(none given)", DESCRIPTIONS[action], ACTIONS[action])
