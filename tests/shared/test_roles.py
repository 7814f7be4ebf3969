"""The roles and their actions: one list, and the rights the README describes."""

from __future__ import annotations

import pytest

from shared.errors import Forbidden
from shared.roles import ACTIONS, DESCRIPTIONS, ROLES, actions_of, may, require


def test_the_roles_are_the_four_of_the_readme() -> None:
    assert ROLES == ("admin", "fleet-manager", "operator", "viewer")
    assert all(set(roles) <= set(ROLES) for roles in ACTIONS.values())
    assert set(DESCRIPTIONS) == set(ACTIONS)


def test_each_role_may_what_it_should_and_nothing_else() -> None:
    assert actions_of("admin") == list(ACTIONS)
    assert actions_of("viewer") == ["read"]
    assert may("fleet-manager", "spec.write") and not may("operator", "spec.write")
    assert may("operator", "session.answer") and not may("fleet-manager", "session.answer")
    assert not may("viewer", "session.create")


def test_an_unknown_role_or_action_may_nothing() -> None:
    assert not may("root", "read")
    assert not may("admin", "spec.delete")
    assert actions_of("root") == []


def test_require_refuses_a_role_left_out_or_not_allowed() -> None:
    require("operator", "session.answer")  # allowed: nothing raised
    with pytest.raises(Forbidden, match=r"^role \(none given\) may not answer queries; allowed: admin, operator$"):
        require(None, "session.answer")
    with pytest.raises(Forbidden, match=r"^role operator may not accept a session's revised specification"):
        require("operator", "session.accept")
