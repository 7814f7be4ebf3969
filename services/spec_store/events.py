"""Session event logs in SQLite: append-only and sequence-numbered per session.

An append carrying an idempotency key already stored returns the stored sequence number instead
of writing twice; the same key with another event is a conflict. The ``events`` table is created
by the repository's first migration (:data:`~services.spec_store.repository.MIGRATIONS`).
"""

from __future__ import annotations

import sqlite3
from contextlib import AbstractContextManager
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Protocol

from shared.contracts.log import SETTLED
from shared.errors import Conflict


@dataclass(frozen=True)
class Event:
    session_id: str
    seq: int
    idem_key: str
    kind: str
    body: bytes
    created_at: str


class _Db(Protocol):
    _db: sqlite3.Connection

    def _tx(self) -> AbstractContextManager[sqlite3.Connection]: ...


class EventLog:
    """Sessions' event logs (mixed into the SQLite repository: uses its ``_db`` and ``_tx``)."""

    def append_event(self: _Db, session_id: str, idem_key: str, kind: str, body: bytes) -> tuple[int, bool]:
        """Append; returns (seq, whether it was new). A reused key with another body is a conflict."""
        with self._tx() as db:
            row = db.execute(
                "SELECT seq, kind, body FROM events WHERE session_id = ? AND idem_key = ?", (session_id, idem_key)
            ).fetchone()
            if row is not None:
                if row[1] != kind or bytes(row[2]) != body:
                    raise Conflict(f"session {session_id}: idempotency key {idem_key!r} was used for another event")
                return int(row[0]), False
            last = db.execute("SELECT MAX(seq) FROM events WHERE session_id = ?", (session_id,)).fetchone()[0]
            seq = (last or 0) + 1
            db.execute(
                "INSERT INTO events VALUES (?, ?, ?, ?, ?, ?)",
                (session_id, seq, idem_key, kind, body, datetime.now(UTC).isoformat(timespec="milliseconds")),
            )
        return seq, True

    def read_events(self: _Db, session_id: str, from_seq: int = 1) -> list[Event]:
        rows = self._db.execute(
            "SELECT session_id, seq, idem_key, kind, body, created_at FROM events"
            " WHERE session_id = ? AND seq >= ? ORDER BY seq",
            (session_id, from_seq),
        ).fetchall()
        return [Event(s, q, k, kind, bytes(b), c) for s, q, k, kind, b, c in rows]

    def sessions(self: _Db) -> list[tuple[str, str, int, bytes | None]]:
        """(session id, kind of its last event, number of events, the last event's body if it is
        :data:`SETTLED`) for every logged session: a learner starting takes a settled session's
        summary from its last event instead of reading and folding its whole log."""
        rows = self._db.execute(
            "SELECT e.session_id, e.kind, e.seq, CASE WHEN e.kind = ? THEN e.body END FROM events e"
            " JOIN (SELECT session_id, MAX(seq) AS s FROM events GROUP BY session_id) m"
            " ON e.session_id = m.session_id AND e.seq = m.s ORDER BY e.session_id",
            (SETTLED,),
        ).fetchall()
        return [(s, k, int(n), None if b is None else bytes(b)) for s, k, n, b in rows]
