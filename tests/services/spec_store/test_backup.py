"""Backups of a data folder's database taken while it is written to, and restoring them."""

from __future__ import annotations

import sqlite3
import stat
import threading
from pathlib import Path

import numpy as np
import pytest

from services.spec_store.backup import backup, restore
from services.spec_store.repository import DATABASE, MIGRATIONS, SqliteRepository
from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid

GEO = {"type": "FeatureCollection", "features": []}
ROBOTS = [f"robot-{k}" for k in range(10)]


def fleet_folder(folder: Path) -> SqliteRepository:
    repo = SqliteRepository(folder / DATABASE)
    h = repo.put_map(OccupancyGrid(np.zeros((4, 5), dtype=np.int8), 0.5, (0.0, 0.0), (), "hall")).map_hash
    repo.create_spec("site", map_hash=h, geojson=GEO, author="ann", message="first", lattice={"step_m": 0.5})
    repo.append_event("s1", "created", "created", b"\x81")
    return repo


def test_a_backup_taken_while_writes_go_on_holds_whole_transactions_and_restores(tmp_path: Path) -> None:
    data = tmp_path / "fleet"
    fleet_folder(data).close()
    writer = SqliteRepository(data / DATABASE)  # another connection, as spec_store's is
    twenty, stop = threading.Event(), threading.Event()
    batches: list[int] = []

    def write() -> None:
        n = 0
        while not stop.is_set():
            n += 1  # one transaction: every robot's record and time together
            writer.put_robot_paths([(r, float(n), f"{r}@{n}".encode()) for r in ROBOTS])
            writer.append_event("s1", f"a{n}", "answer", b"\x82")
            batches.append(n)
            if n == 20:
                twenty.set()

    thread = threading.Thread(target=write)
    thread.start()
    try:
        assert twenty.wait(30)
        copied = backup(data, tmp_path / "b.sqlite3")
    finally:
        stop.set()
        thread.join(30)
    writer.close()
    assert batches[-1] >= 20  # the writes went on to the end
    copy = sqlite3.connect(tmp_path / "b.sqlite3")
    assert copy.execute("PRAGMA journal_mode").fetchone()[0] == "delete"  # one file, nothing beside it
    assert copy.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    times = {t for (t,) in copy.execute("SELECT published_at FROM robot_paths")}
    assert len(times) == 1, times  # no transaction cut in two
    [n] = times
    # batch n's robot paths and its event are two transactions: the copy may fall between them
    events = copy.execute("SELECT COUNT(*) FROM events").fetchone()[0]
    assert n >= 20 and events in (n, 1 + n)
    copy.close()
    assert (copied.schema_version, copied.specs, copied.sessions) == (len(MIGRATIONS), 1, 1)
    assert stat.S_IMODE((tmp_path / "b.sqlite3").stat().st_mode) == 0o600
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no partial file left

    back = restore(tmp_path / "b.sqlite3", tmp_path / "restored")
    assert back.kept is None and back.sessions == 1
    repo = SqliteRepository(tmp_path / "restored" / DATABASE)
    assert repo.get_spec("site").version == 1 and len(repo.read_events("s1")) == events
    assert repo.robot_paths() == [f"{r}@{int(n)}".encode() for r in ROBOTS]
    repo.close()


def test_a_restore_keeps_the_database_it_replaces_and_refuses_what_it_cannot_read(tmp_path: Path) -> None:
    data = tmp_path / "fleet"
    repo = fleet_folder(data)
    backup(data, tmp_path / "b.sqlite3")
    repo.add_version("site", base_version=1, geojson=GEO, author="bob", message="after the backup")
    repo.close()
    before = (data / DATABASE).read_bytes()
    junk = tmp_path / "junk.sqlite3"
    junk.write_bytes(b"not a database" * 100)
    bare = tmp_path / "bare.sqlite3"
    sqlite3.connect(bare).execute("CREATE TABLE t (x)").connection.close()
    newer = tmp_path / "newer.sqlite3"
    backup(data, newer)
    db = sqlite3.connect(newer)
    db.execute(f"PRAGMA user_version = {len(MIGRATIONS) + 1}")
    db.close()
    for source, expected in (
        (tmp_path / "none.sqlite3", "--from: expected a prefleet database file"),
        (junk, "--from: expected a prefleet database (file is not a database)"),
        (bare, "--from: expected a prefleet database (this SQLite file has no prefleet schema)"),
        (newer, f"--from: expected a database of schema version {len(MIGRATIONS)} or lower"),
    ):
        with pytest.raises(InvalidInput) as err:
            restore(source, data)
        assert err.value.message.startswith(expected), err.value.message
        assert (data / DATABASE).read_bytes() == before and sorted(p.name for p in data.iterdir()) == [DATABASE]

    back = restore(tmp_path / "b.sqlite3", data)
    assert back.kept is not None and back.kept.parent == data
    assert [v.message for v in SqliteRepository(back.kept).list_versions("site")] == ["first", "after the backup"]
    assert [v.message for v in SqliteRepository(data / DATABASE).list_versions("site")] == ["first"]


def test_a_backup_names_what_is_wrong_and_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput) as err:
        backup(tmp_path / "none", tmp_path / "b.sqlite3")
    assert err.value.field == "--data-dir" and not (tmp_path / "none").exists()
    fleet_folder(tmp_path / "fleet").close()
    (tmp_path / "b.sqlite3").write_bytes(b"an earlier backup")
    with pytest.raises(InvalidInput, match="does not exist yet") as err:
        backup(tmp_path / "fleet", tmp_path / "b.sqlite3")
    assert err.value.field == "--to" and (tmp_path / "b.sqlite3").read_bytes() == b"an earlier backup"
    with pytest.raises(InvalidInput, match="an existing folder") as err:
        backup(tmp_path / "fleet", tmp_path / "no" / "b.sqlite3")
    assert err.value.field == "--to"
