import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from services.spec_store.main import check_database, open_repository
from services.spec_store.repository import DATABASE, LEGACY_LATTICE, MIGRATIONS, SqliteRepository, schema_version_of
from shared.contracts.log import EVENT_TYPES
from shared.errors import AlreadyExists, Conflict, InvalidInput, NotFound
from shared.maps.grid import OccupancyGrid, PointOfInterest

GEO = {"type": "FeatureCollection", "features": []}
LAT = {"kind": "lattice", "step_m": 0.25}  # the repository stores what the service validated


def grid(value: int = 0) -> OccupancyGrid:
    cells = np.zeros((4, 5), dtype=np.int8)
    cells[1, 2] = value
    return OccupancyGrid(cells, 0.5, (1.0, 2.0), (PointOfInterest("dock", 1.2, 2.2, "dock"),), "hall")


def test_maps_are_stored_once_by_content(tmp_path: Path) -> None:
    repo = SqliteRepository(tmp_path / "s.db")
    first = repo.put_map(grid())
    h = first.map_hash
    assert first.created and (repo.put_map(grid()).map_hash, repo.put_map(grid()).created) == (h, False)
    back = repo.get_map(h)
    assert back.content_hash() == h and back.points_of_interest == grid().points_of_interest
    assert repo.put_map(grid(100)).map_hash != h
    with pytest.raises(NotFound):
        repo.get_map("0" * 64)


def test_points_of_interest_are_replaced_whole_and_keep_the_map_hash(tmp_path: Path) -> None:
    repo = SqliteRepository(tmp_path / "s.db")
    h = repo.put_map(grid()).map_hash
    new = [PointOfInterest("bay-1", 1.5, 2.5), PointOfInterest("bay-2", 2.5, 3.0, "dock")]
    assert repo.set_pois(h, new) == new
    back = repo.get_map(h)
    assert back.content_hash() == h and list(back.points_of_interest) == new
    repo.set_pois(h, [])
    assert repo.get_map(h).points_of_interest == ()  # an empty list removes them all
    with pytest.raises(NotFound):
        repo.set_pois("0" * 64, new)


def test_versions_are_linear_immutable_and_guarded(tmp_path: Path) -> None:
    repo = SqliteRepository(tmp_path / "s.db")
    h = repo.put_map(grid()).map_hash
    v1 = repo.create_spec("site", map_hash=h, geojson=GEO, author="ann", message="first", lattice=LAT)
    with pytest.raises(AlreadyExists):
        repo.create_spec("site", map_hash=h, geojson=GEO, author="ann", message="again", lattice=LAT)
    with pytest.raises(NotFound):
        repo.create_spec("other", map_hash="f" * 64, geojson=GEO, author="ann", message="no map", lattice=LAT)
    v2 = repo.add_version(
        "site", base_version=1, geojson={**GEO, "name": "b"}, author="bob", message="second", weights=(1.0, 2.0)
    )
    assert (v2.version, v2.parent, v2.weights) == (2, 1, (1.0, 2.0))
    with pytest.raises(Conflict, match="not the latest"):
        repo.add_version("site", base_version=1, geojson=GEO, author="bob", message="stale")
    assert [v.version for v in repo.list_versions("site")] == [1, 2]
    assert [v.version for v in repo.list_versions("site", limit=1)] == [1]  # a page: after 0, one version
    assert [v.version for v in repo.list_versions("site", after=1, limit=5)] == [2]
    assert repo.list_versions("site", after=2) == []  # past the last version: an empty page, not a missing spec
    with pytest.raises(NotFound):
        repo.list_versions("nope", after=2)
    assert repo.get_spec("site").version == 2 and repo.get_spec("site", 1) == v1
    assert [v.spec_id for v in repo.list_specs()] == ["site"]
    with pytest.raises(NotFound):
        repo.get_spec("site", 9)


def test_data_survives_reopening_and_schema_is_versioned(tmp_path: Path) -> None:
    path = tmp_path / "s.db"
    repo = SqliteRepository(path)
    h = repo.put_map(grid()).map_hash
    repo.create_spec("site", map_hash=h, geojson=GEO, author="a", message="m", lattice=LAT)
    repo.close()
    again = SqliteRepository(path)
    assert again.get_spec("site").map_hash == h and again.schema_version == len(MIGRATIONS)
    assert sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_a_database_from_a_newer_version_is_refused_saying_what_to_do_and_left_as_it_was(tmp_path: Path) -> None:
    """It said only "expected schema version <= 5 (a newer prefleet wrote it), got 6"."""
    path = tmp_path / DATABASE
    db = sqlite3.connect(path)
    db.execute("PRAGMA journal_mode=WAL")
    db.execute("CREATE TABLE later (x)")
    db.execute("PRAGMA user_version = 99")
    db.close()
    before = path.read_bytes()
    with pytest.raises(InvalidInput, match="newer prefleet") as err:
        SqliteRepository(path)
    assert err.value.field == "database"
    for check in (check_database, open_repository):
        with pytest.raises(InvalidInput) as err:
            check(tmp_path)
        assert err.value.message == (
            f"--data-dir: expected a database of schema version {len(MIGRATIONS)} or lower (this prefleet's); "
            f"{path} has version 99, written by a newer prefleet: run that prefleet on it, or restore a backup "
            "taken before the upgrade (prefleet restore)"
        )
    assert path.read_bytes() == before and schema_version_of(path) == 99
    check_database(tmp_path / "none")  # no database yet: spec_store makes one
    assert schema_version_of(tmp_path / "none" / DATABASE) is None and not (tmp_path / "none").exists()
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / DATABASE).write_bytes(b"not sqlite" * 100)
    with pytest.raises(InvalidInput, match="is a prefleet database") as err:
        check_database(tmp_path / "junk")
    assert err.value.field == "--data-dir"


def test_versions_keep_their_lattice_and_a_stored_map_keeps_its_own(tmp_path: Path) -> None:
    repo = SqliteRepository(tmp_path / "s.db")
    h = repo.put_map(grid(), {"step_m": 1.0}).map_hash
    assert repo.map_lattice(h) == {"step_m": 1.0}
    v1 = repo.create_spec("site", map_hash=h, geojson=GEO, author="a", message="m", lattice=LAT)
    v2 = repo.add_version("site", base_version=1, geojson=GEO, author="a", message="same lattice")
    v3 = repo.add_version("site", base_version=2, geojson=GEO, author="a", message="new", lattice={"step_m": 0.5})
    assert v1.lattice == v2.lattice == LAT and v3.lattice == {"step_m": 0.5}
    with pytest.raises(Conflict, match=r"hall .*another lattice \(step_m 1\.0 stored, 2\.0 given\)") as refused:
        repo.put_map(grid(), {"step_m": 2.0})
    assert refused.value.field == "lattice"
    assert repo.map_lattice(h) == {"step_m": 1.0} and repo.get_spec("site", 1).lattice == LAT
    again = repo.put_map(grid(), {"step_m": 1.0})  # the same lattice again, or none, is the stored map
    assert (again.created, again.lattice) == (False, {"step_m": 1.0}) == (repo.put_map(grid()).created, again.lattice)


def test_a_map_uploaded_again_is_the_stored_one_with_its_first_name(tmp_path: Path) -> None:
    repo = SqliteRepository(tmp_path / "s.db")
    first = repo.put_map(grid())
    renamed = OccupancyGrid(grid().cells, 0.5, (1.0, 2.0), (), "hall-copy")  # same content, no points
    again = repo.put_map(renamed)
    assert (again.map_hash, again.created, again.name) == (first.map_hash, False, "hall")
    assert again.pois == grid().points_of_interest  # the stored ones, kept
    assert repo.get_map(first.map_hash).name == "hall"


def test_data_written_before_lattices_were_stored_keeps_the_lattice_it_was_planned_on(tmp_path: Path) -> None:
    path = tmp_path / "old.db"
    db = sqlite3.connect(path)
    for script in MIGRATIONS[:2]:
        for statement in filter(str.strip, script.split(";")):
            db.execute(statement)
    db.execute("PRAGMA user_version = 2")
    db.execute("INSERT INTO maps VALUES ('h', 'm', 1, 1, 0.5, 0, 0, x'00', '[]', 't')")
    db.execute("INSERT INTO spec_versions VALUES ('site', 1, NULL, 'h', 'a', 'm', 't', '{}', NULL)")
    db.commit()
    db.close()
    repo = SqliteRepository(path)
    legacy = json.loads(LEGACY_LATTICE)
    assert repo.get_spec("site").lattice == legacy and repo.map_lattice("h") == legacy
    assert legacy["step_m"] == 0.5 and legacy["features"] == "count"


# The session event kinds every learner of a schema version can read: a schema's oldest learner
# (version 5: the commit that added robot_styles) set aside a session whose log held another kind.
READABLE_KINDS = {
    5: {"created", "query", "answer", "closed"},
    6: {"created", "query", "answer", "correction", "modification", "proposal", "proposal-decision", "finished"}
    | {"closed", "accepted", "close", "released"},
}
READABLE_KINDS[7] = READABLE_KINDS[6] | {"settled"}


def test_an_event_kind_older_learners_cannot_read_comes_with_a_schema_version() -> None:
    """Logs of this version hold kinds the learners of version 5 cannot read, and the version
    was 5: an older prefleet opened the folder and hid the sessions it could not replay."""
    kinds = set(EVENT_TYPES)
    current = len(MIGRATIONS)
    assert current in READABLE_KINDS, "a new migration: say which event kinds its learners read"
    assert kinds <= READABLE_KINDS[current], (
        f"event kinds {sorted(kinds - READABLE_KINDS[current])} are new: add a migration (MIGRATIONS),"
        " so that an older prefleet refuses the database, and its line here"
    )


def test_a_database_of_schema_4_is_upgraded_with_everything_it_held(tmp_path: Path) -> None:
    """The schema before driving styles (prefleet f7868a5 wrote it, data like its bring-up's): every
    row reads after the upgrade, and styles and new versions are written beside them."""
    path = tmp_path / DATABASE
    db = sqlite3.connect(path)
    for script in MIGRATIONS[:4]:
        for statement in filter(str.strip, script.split(";")):
            db.execute(statement)
    db.execute("PRAGMA user_version = 4")
    lattice = json.dumps(LAT)
    cells = np.zeros((4, 5), dtype=np.int8)
    h = grid().content_hash()
    db.execute(
        "INSERT INTO maps VALUES (?, 'hall', 4, 5, 0.5, 1.0, 2.0, ?, '[[\"dock\", 1.2, 2.2, \"dock\"]]', 't', ?)",
        (h, cells.tobytes(), lattice),
    )
    db.execute("INSERT INTO spec_versions VALUES ('site', 1, NULL, ?, 'a', 'm', 't', '{}', NULL, ?)", (h, lattice))
    db.execute("INSERT INTO spec_versions VALUES ('site', 2, 1, ?, 'a', 'n', 't', '{}', '[1.5]', ?)", (h, lattice))
    db.execute("INSERT INTO events VALUES ('s1', 1, 'created', 'created', x'81', 't')")
    db.execute("INSERT INTO events VALUES ('s1', 2, 'q1', 'query', x'82', 't')")
    db.execute("INSERT INTO fleet VALUES ('fleet', '{\"assignments\": []}', 't')")
    db.execute("INSERT INTO robot_paths VALUES ('robot-1', x'83', 1.0)")
    db.commit()
    db.close()
    repo = SqliteRepository(path)
    assert repo.schema_version == len(MIGRATIONS)
    assert repo.get_map(h).points_of_interest == grid().points_of_interest and repo.map_lattice(h) == LAT
    assert [(v.version, v.weights, v.lattice) for v in repo.list_versions("site")] == [(1, None, LAT), (2, (1.5,), LAT)]
    assert [(e.seq, e.kind, e.body) for e in repo.read_events("s1")] == [(1, "created", b"\x81"), (2, "query", b"\x82")]
    assert repo.append_event("s1", "q1", "query", b"\x82") == (2, False)  # idempotency keys still hold
    assert repo.get_fleet("fleet") == {"assignments": []} and repo.robot_paths() == [b"\x83"]
    assert repo.list_styles() == []
    assert repo.add_version("site", base_version=2, geojson=GEO, author="b", message="after").version == 3
