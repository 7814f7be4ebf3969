"""The system of record: maps, specification versions and session event logs in SQLite.

Maps are stored once under their content hash. Specification versions are immutable and
linear per spec: version ``n + 1`` names ``n`` as its parent. Event logs are append-only and
sequence-numbered per session; an append carrying an idempotency key already stored returns
the stored sequence number instead of writing twice. Every write is one transaction.

Maps (:class:`~services.spec_store.maps.MapStorage`), the event logs
(:class:`~services.spec_store.events.EventLog`) and robot types' styles
(:class:`~services.spec_store.styles.StyleStorage`) are mixed into :class:`SqliteRepository`
from their own modules; the tables of all of them are created by :data:`MIGRATIONS` here.

The schema version (``PRAGMA user_version``, the number of migrations run) covers everything
stored, the kinds of session events included: whatever an older prefleet could not read gets a
migration, even one that changes no table, so that such a prefleet refuses the database.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

from services.spec_store.events import Event, EventLog
from services.spec_store.maps import LEGACY_LATTICE, MapStorage, StoredMap
from services.spec_store.styles import STYLES_MIGRATION, StyleStorage, StyleVersion
from shared.errors import AlreadyExists, Conflict, InvalidInput, NotFound
from shared.maps.grid import OccupancyGrid, PointOfInterest

__all__ = [
    "DATABASE",
    "LEGACY_LATTICE",
    "MIGRATIONS",
    "Event",
    "SpecRepository",
    "SpecVersion",
    "SqliteRepository",
    "StoredMap",
    "refuse_newer",
    "schema_version_of",
]

DATABASE = "prefleet.sqlite3"  # its file's name in a data folder

MIGRATIONS: tuple[str, ...] = (
    """
    CREATE TABLE maps (
        hash TEXT PRIMARY KEY, name TEXT NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
        resolution REAL NOT NULL, origin_x REAL NOT NULL, origin_y REAL NOT NULL, cells BLOB NOT NULL,
        pois TEXT NOT NULL, created_at TEXT NOT NULL);
    CREATE TABLE spec_versions (
        spec_id TEXT NOT NULL, version INTEGER NOT NULL, parent INTEGER, map_hash TEXT NOT NULL REFERENCES maps(hash),
        author TEXT NOT NULL, message TEXT NOT NULL, created_at TEXT NOT NULL, geojson TEXT NOT NULL,
        weights TEXT, PRIMARY KEY (spec_id, version));
    CREATE TABLE events (
        session_id TEXT NOT NULL, seq INTEGER NOT NULL, idem_key TEXT NOT NULL, kind TEXT NOT NULL,
        body BLOB NOT NULL, created_at TEXT NOT NULL, PRIMARY KEY (session_id, seq), UNIQUE (session_id, idem_key));
    """,
    """
    CREATE TABLE fleet (name TEXT PRIMARY KEY, doc TEXT NOT NULL, updated_at TEXT NOT NULL);
    """,
    f"""
    ALTER TABLE maps ADD COLUMN lattice TEXT NOT NULL DEFAULT '{LEGACY_LATTICE}';
    ALTER TABLE spec_versions ADD COLUMN lattice TEXT NOT NULL DEFAULT '{LEGACY_LATTICE}';
    """,
    """
    CREATE TABLE robot_paths (robot_id TEXT PRIMARY KEY, record BLOB NOT NULL, published_at REAL NOT NULL);
    """,
    STYLES_MIGRATION,
    # Only the version goes up: session logs may hold events a learner of version 5 cannot read
    # (correction, modification, proposal, proposal-decision, accepted, close, released, finished),
    # so such a prefleet refuses the database instead of setting those sessions aside.
    "SELECT 1",
    # Only the version goes up: a finished session's log may end with a 'settled' event (its
    # summary, so that a starting learner need not fold it), which a learner of version 6 cannot read.
    "SELECT 1",
)


def refuse_newer(found: int, path: Path, field: str = "database") -> None:
    """Refuse, naming ``field``, a database of a schema version above this prefleet's (a newer
    prefleet wrote it: this one might misread it, and its writes could break it for that one)."""
    if found > len(MIGRATIONS):
        raise InvalidInput(
            field,
            f"a database of schema version {len(MIGRATIONS)} or lower (this prefleet's); {path} has version "
            f"{found}, written by a newer prefleet: run that prefleet on it, or restore a backup taken before "
            "the upgrade (prefleet restore)",
        )


def schema_version_of(path: Path) -> int | None:
    """The schema version of the database file at ``path``, read without writing to it (None: no
    file there, or something else than a file)."""
    if not path.is_file():
        return None
    db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    try:
        return int(db.execute("PRAGMA user_version").fetchone()[0])
    finally:
        db.close()


@dataclass(frozen=True)
class SpecVersion:
    spec_id: str
    version: int
    parent: int | None
    map_hash: str
    author: str
    message: str
    created_at: str
    geojson: dict[str, Any]
    weights: tuple[float | None, ...] | None
    lattice: dict[str, Any]


class SpecRepository(Protocol):
    """What the spec_store service needs from storage."""

    def put_map(self, grid: OccupancyGrid, lattice: dict[str, Any] | None = None) -> StoredMap: ...
    def get_map(self, map_hash: str) -> OccupancyGrid: ...
    def map_lattice(self, map_hash: str) -> dict[str, Any]: ...
    def set_pois(self, map_hash: str, pois: list[PointOfInterest]) -> list[PointOfInterest]: ...
    def create_spec(
        self,
        spec_id: str,
        *,
        map_hash: str,
        geojson: dict[str, Any],
        author: str,
        message: str,
        lattice: dict[str, Any],
    ) -> SpecVersion: ...
    def add_version(
        self,
        spec_id: str,
        *,
        base_version: int,
        geojson: dict[str, Any],
        author: str,
        message: str,
        weights: tuple[float | None, ...] | None = None,
        lattice: dict[str, Any] | None = None,
    ) -> SpecVersion: ...
    def get_spec(self, spec_id: str, version: int | None = None) -> SpecVersion: ...
    def list_versions(self, spec_id: str, after: int = 0, limit: int | None = None) -> list[SpecVersion]: ...
    def list_specs(self) -> list[SpecVersion]: ...
    def append_event(self, session_id: str, idem_key: str, kind: str, body: bytes) -> tuple[int, bool]: ...
    def read_events(self, session_id: str, from_seq: int = 1) -> list[Event]: ...
    def sessions(self) -> list[tuple[str, str, int, bytes | None]]: ...
    def put_fleet(self, name: str, doc: dict[str, Any]) -> None: ...
    def get_fleet(self, name: str) -> dict[str, Any]: ...
    def put_robot_paths(self, records: list[tuple[str, float, bytes]]) -> None: ...
    def robot_paths(self) -> list[bytes]: ...
    def put_style(
        self, robot_type: str, style: dict[str, Any], *, author: str, message: str, base_version: int | None
    ) -> StyleVersion: ...
    def get_style(self, robot_type: str, version: int | None = None) -> StyleVersion: ...
    def list_styles(self, robot_type: str | None = None) -> list[StyleVersion]: ...


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


class SqliteRepository(MapStorage, StyleStorage, EventLog):
    """:class:`SpecRepository` on one SQLite file (WAL; one connection guarded by a lock)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None, timeout=30)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA foreign_keys=ON")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._migrate()

    def close(self) -> None:
        with self._lock:
            self._db.close()

    @property
    def schema_version(self) -> int:
        return int(self._db.execute("PRAGMA user_version").fetchone()[0])

    def _migrate(self) -> None:
        with self._tx() as db:
            current = int(db.execute("PRAGMA user_version").fetchone()[0])
            refuse_newer(current, self.path)
            for number, script in enumerate(MIGRATIONS[current:], start=current + 1):
                for statement in filter(str.strip, script.split(";")):
                    db.execute(statement)
                db.execute(f"PRAGMA user_version = {number}")

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    # -- maps: MapStorage --------------------------------------------------------------

    # -- specs ---------------------------------------------------------------------------
    def _insert_version(self, db: sqlite3.Connection, v: SpecVersion) -> None:
        db.execute(
            "INSERT INTO spec_versions VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                v.spec_id,
                v.version,
                v.parent,
                v.map_hash,
                v.author,
                v.message,
                v.created_at,
                json.dumps(v.geojson),
                json.dumps(list(v.weights)) if v.weights is not None else None,
                json.dumps(v.lattice),
            ),
        )

    def create_spec(
        self,
        spec_id: str,
        *,
        map_hash: str,
        geojson: dict[str, Any],
        author: str,
        message: str,
        lattice: dict[str, Any],
    ) -> SpecVersion:
        v = SpecVersion(spec_id, 1, None, map_hash, author, message, _now(), geojson, None, lattice)
        with self._tx() as db:
            if db.execute("SELECT 1 FROM spec_versions WHERE spec_id = ?", (spec_id,)).fetchone():
                raise AlreadyExists("spec", spec_id)
            if not db.execute("SELECT 1 FROM maps WHERE hash = ?", (map_hash,)).fetchone():
                raise NotFound("map", map_hash)
            self._insert_version(db, v)
        return v

    def add_version(
        self,
        spec_id: str,
        *,
        base_version: int,
        geojson: dict[str, Any],
        author: str,
        message: str,
        weights: tuple[float | None, ...] | None = None,
        lattice: dict[str, Any] | None = None,
    ) -> SpecVersion:
        """Version ``latest + 1``; refuses a ``base_version`` that is not the latest (a lost update).

        Without ``lattice`` the new version keeps the lattice of the version it replaces.
        """
        with self._tx() as db:
            row = db.execute(
                "SELECT version, map_hash, lattice FROM spec_versions WHERE spec_id = ? ORDER BY version DESC LIMIT 1",
                (spec_id,),
            ).fetchone()
            if row is None:
                raise NotFound("spec", spec_id)
            latest, map_hash, parent_lattice = row
            if base_version != latest:
                raise Conflict(
                    f"spec {spec_id}: base_version {base_version} is not the latest version {latest}", "base_version"
                )
            chosen = lattice if lattice is not None else json.loads(parent_lattice)
            v = SpecVersion(spec_id, latest + 1, latest, map_hash, author, message, _now(), geojson, weights, chosen)
            self._insert_version(db, v)
        return v

    @staticmethod
    def _version(row: tuple[Any, ...]) -> SpecVersion:
        sid, ver, parent, mh, author, msg, created, geo, weights, lattice = row
        w = tuple(json.loads(weights)) if weights is not None else None
        return SpecVersion(sid, ver, parent, mh, author, msg, created, json.loads(geo), w, json.loads(lattice))

    def get_spec(self, spec_id: str, version: int | None = None) -> SpecVersion:
        if version is None:
            row = self._db.execute(
                "SELECT * FROM spec_versions WHERE spec_id = ? ORDER BY version DESC LIMIT 1", (spec_id,)
            ).fetchone()
        else:
            row = self._db.execute(
                "SELECT * FROM spec_versions WHERE spec_id = ? AND version = ?", (spec_id, version)
            ).fetchone()
        if row is None:
            raise NotFound("spec version" if version else "spec", f"{spec_id}@{version}" if version else spec_id)
        return self._version(row)

    def list_versions(self, spec_id: str, after: int = 0, limit: int | None = None) -> list[SpecVersion]:
        """The spec's versions oldest first: those after version ``after``, at most ``limit`` (None:
        every one), read by the primary key (spec id, version) from ``after`` on."""
        rows = self._db.execute(
            "SELECT * FROM spec_versions WHERE spec_id = ? AND version > ? ORDER BY version LIMIT ?",
            (spec_id, after, -1 if limit is None else limit),
        ).fetchall()
        if not rows and not self._db.execute("SELECT 1 FROM spec_versions WHERE spec_id = ?", (spec_id,)).fetchone():
            raise NotFound("spec", spec_id)
        return [self._version(r) for r in rows]

    def list_specs(self) -> list[SpecVersion]:
        rows = self._db.execute(
            "SELECT s.* FROM spec_versions s"
            " JOIN (SELECT spec_id, MAX(version) AS v FROM spec_versions GROUP BY spec_id) m"
            " ON s.spec_id = m.spec_id AND s.version = m.v ORDER BY s.spec_id"
        ).fetchall()
        return [self._version(r) for r in rows]

    # -- fleet (tasks and robot assignments) ---------------------------------------------
    def put_fleet(self, name: str, doc: dict[str, Any]) -> None:
        with self._tx() as db:
            db.execute("INSERT OR REPLACE INTO fleet VALUES (?, ?, ?)", (name, json.dumps(doc), _now()))

    def get_fleet(self, name: str) -> dict[str, Any]:
        row = self._db.execute("SELECT doc FROM fleet WHERE name = ?", (name,)).fetchone()
        if row is None:
            raise NotFound("fleet", name)
        result: dict[str, Any] = json.loads(row[0])
        return result

    # -- robots' last paths ----------------------------------------------------------------
    def put_robot_paths(self, records: list[tuple[str, float, bytes]]) -> None:
        """Keep each robot's newest record: (robot id, published at (s since the epoch), record)."""
        with self._tx() as db:
            db.executemany(
                "INSERT INTO robot_paths VALUES (?, ?, ?) ON CONFLICT(robot_id) DO UPDATE SET"
                " record = excluded.record, published_at = excluded.published_at"
                " WHERE excluded.published_at >= robot_paths.published_at",
                [(r, b, t) for r, t, b in records],
            )

    def robot_paths(self) -> list[bytes]:
        return [bytes(r[0]) for r in self._db.execute("SELECT record FROM robot_paths ORDER BY robot_id")]
