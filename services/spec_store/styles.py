"""Driving styles of robot types in SQLite: immutable versions, linear per robot type.

A style (thesis chapter 8: demonstrations, ``w_hat`` and the chosen control set) is stored as
the JSON of :meth:`shared.control_sets.DrivingStyle.to_dict`, validated before it is written.
Version ``n + 1`` names ``n`` as its parent, like specification versions.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from contextlib import AbstractContextManager
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Protocol

from shared.contracts.store import stale_style
from shared.errors import Conflict, NotFound

STYLES_MIGRATION = """
    CREATE TABLE robot_styles (
        robot_type TEXT NOT NULL, version INTEGER NOT NULL, parent INTEGER, author TEXT NOT NULL,
        message TEXT NOT NULL, created_at TEXT NOT NULL, style TEXT NOT NULL, PRIMARY KEY (robot_type, version));
    """


@dataclass(frozen=True)
class StyleVersion:
    robot_type: str
    version: int
    parent: int | None
    author: str
    message: str
    created_at: str
    style: dict[str, Any]


class _Db(Protocol):
    _db: sqlite3.Connection

    def _tx(self) -> AbstractContextManager[sqlite3.Connection]: ...


def _row(row: tuple[Any, ...]) -> StyleVersion:
    rt, ver, parent, author, msg, created, doc = row
    return StyleVersion(rt, int(ver), parent, author, msg, created, json.loads(doc))


class StyleStorage:
    """Robot types' style versions (mixed into the SQLite repository: uses its ``_db`` and ``_tx``)."""

    def put_style(
        self: _Db, robot_type: str, style: dict[str, Any], *, author: str, message: str, base_version: int | None
    ) -> StyleVersion:
        """Version ``latest + 1`` (1 for a new type); ``base_version`` other than the latest is a lost update."""
        with self._tx() as db:
            row = db.execute("SELECT MAX(version) FROM robot_styles WHERE robot_type = ?", (robot_type,)).fetchone()
            latest = row[0]
            if base_version is not None and base_version != latest:
                raise Conflict(stale_style(robot_type, base_version, latest), "base_version")
            v = StyleVersion(
                robot_type,
                (latest or 0) + 1,
                latest,
                author,
                message,
                datetime.now(UTC).isoformat(timespec="milliseconds"),
                style,
            )
            db.execute(
                "INSERT INTO robot_styles VALUES (?, ?, ?, ?, ?, ?, ?)",
                (v.robot_type, v.version, v.parent, v.author, v.message, v.created_at, json.dumps(style)),
            )
        return v

    def get_style(self: _Db, robot_type: str, version: int | None = None) -> StyleVersion:
        if version is None:
            row = self._db.execute(
                "SELECT * FROM robot_styles WHERE robot_type = ? ORDER BY version DESC LIMIT 1", (robot_type,)
            ).fetchone()
        else:
            row = self._db.execute(
                "SELECT * FROM robot_styles WHERE robot_type = ? AND version = ?", (robot_type, version)
            ).fetchone()
        if row is None:
            raise NotFound("robot type style", robot_type if version is None else f"{robot_type}@{version}")
        return _row(row)

    def list_styles(self: _Db, robot_type: str | None = None) -> list[StyleVersion]:
        """Every version of one robot type, or the latest version of every robot type."""
        if robot_type is not None:
            rows: Iterator[tuple[Any, ...]] = self._db.execute(
                "SELECT * FROM robot_styles WHERE robot_type = ? ORDER BY version", (robot_type,)
            )
        else:
            rows = self._db.execute(
                "SELECT s.* FROM robot_styles s JOIN (SELECT robot_type, MAX(version) AS v FROM robot_styles"
                " GROUP BY robot_type) m ON s.robot_type = m.robot_type AND s.version = m.v ORDER BY s.robot_type"
            )
        return [_row(r) for r in rows]
