"""spec_store's fleet document: written with its format version, read back, and one written by a
newer prefleet refused naming its format (real SQLite; the handlers called directly)."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any, cast

import pytest

from services.spec_store.repository import SqliteRepository
from services.spec_store.service import SpecStoreService
from shared.contracts import store as st
from shared.errors import InvalidInput

DOC = {
    "robot_id": "r1",
    "spec_id": "wh",
    "task": {"task_id": "t", "start": {"x": 1.0, "y": 2.0}, "goal": {"x": 3.0, "y": 4.0}},
}


def service(tmp_path: Path) -> tuple[SpecStoreService, Path]:
    db = tmp_path / "store.sqlite3"
    return SpecStoreService(SqliteRepository(db), cast(Any, None), "site"), db


def stored(db: Path, doc: dict[str, Any]) -> None:
    """Overwrite the stored fleet document ``main`` as another prefleet would have written it."""
    with sqlite3.connect(db) as con:
        con.execute("UPDATE fleet SET doc = ? WHERE name = 'main'", (json.dumps(doc),))


def test_a_fleet_document_is_written_with_its_format_and_read_back(tmp_path: Path) -> None:
    svc, db = service(tmp_path)
    doc = st.FleetDoc.model_validate({"assignments": [DOC]}, strict=False)
    svc.fleet_put(st.FleetPut(name="main", doc=doc), "learner")
    with sqlite3.connect(db) as con:
        [(text,)] = con.execute("SELECT doc FROM fleet WHERE name = 'main'").fetchall()
    assert json.loads(text)["format"] == st.FLEET_FORMAT
    assert svc.fleet_get(st.FleetGet(name="main")).doc == doc


def test_a_fleet_document_stored_before_the_format_field_is_read_as_format_1(tmp_path: Path) -> None:
    svc, db = service(tmp_path)
    svc.fleet_put(st.FleetPut(name="main", doc=st.FleetDoc()), "learner")
    stored(db, {"assignments": [DOC]})
    got = svc.fleet_get(st.FleetGet(name="main")).doc
    assert got.format == 1 and [a.robot_id for a in got.assignments] == ["r1"]


def test_a_fleet_document_of_a_newer_format_is_refused_naming_its_format(tmp_path: Path) -> None:
    svc, db = service(tmp_path)
    svc.fleet_put(st.FleetPut(name="main", doc=st.FleetDoc()), "learner")
    stored(db, {"format": st.FLEET_FORMAT + 1, "assignments": [{**DOC, "battery_floor": 0.2}], "zones": []})
    with pytest.raises(InvalidInput) as err:
        svc.fleet_get(st.FleetGet(name="main"))
    assert err.value.field == "fleet.format"  # before: an internal error (a pydantic error escaped)
    assert f"1 to {st.FLEET_FORMAT}" in err.value.message and "newer prefleet" in err.value.message
