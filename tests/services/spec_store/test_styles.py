"""Robot types' style versions in SQLite: linear versions, lost updates refused, latest per type."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.spec_store.repository import MIGRATIONS, SqliteRepository
from shared.errors import Conflict, NotFound


def test_style_versions_are_linear_per_robot_type(tmp_path: Path) -> None:
    repo = SqliteRepository(tmp_path / "s.db")
    a1 = repo.put_style("tugger", {"name": "a"}, author="ann", message="first", base_version=None)
    a2 = repo.put_style("tugger", {"name": "b"}, author="bob", message="second", base_version=1)
    b1 = repo.put_style("forklift", {"name": "c"}, author="ann", message="", base_version=None)
    assert (a1.version, a1.parent, a2.version, a2.parent, b1.version) == (1, None, 2, 1, 1)
    assert repo.get_style("tugger").style == {"name": "b"}
    assert repo.get_style("tugger", 1).style == {"name": "a"}
    assert [(v.robot_type, v.version) for v in repo.list_styles()] == [("forklift", 1), ("tugger", 2)]
    assert [v.version for v in repo.list_styles("tugger")] == [1, 2]
    with pytest.raises(Conflict, match="base_version 1 is not the latest; the latest style version is 2"):
        repo.put_style("tugger", {"name": "x"}, author="c", message="", base_version=1)
    with pytest.raises(Conflict, match="base_version 1 is not the latest; it has no style yet"):
        repo.put_style("crane", {"name": "x"}, author="c", message="", base_version=1)
    with pytest.raises(NotFound):
        repo.get_style("tugger", 3)
    with pytest.raises(NotFound):
        repo.get_style("crane")
    repo.close()
    reopened = SqliteRepository(tmp_path / "s.db")  # stored, and the schema is current
    assert reopened.schema_version == len(MIGRATIONS)
    assert reopened.get_style("forklift").author == "ann"
