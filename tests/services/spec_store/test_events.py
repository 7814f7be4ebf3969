"""Session event logs in SQLite: append-only, sequence-numbered per session, idempotent appends."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.spec_store.repository import SqliteRepository
from shared.errors import Conflict


def test_event_log_is_append_only_with_idempotency(tmp_path: Path) -> None:
    repo = SqliteRepository(tmp_path / "s.db")
    assert repo.append_event("s1", "k1", "created", b"a") == (1, True)
    assert repo.append_event("s1", "k2", "answer", b"b") == (2, True)
    assert repo.append_event("s1", "k1", "created", b"a") == (1, False)  # a retried append is stored once
    with pytest.raises(Conflict):
        repo.append_event("s1", "k1", "created", b"other")
    assert repo.append_event("s2", "k1", "created", b"x") == (1, True)
    assert [e.seq for e in repo.read_events("s1")] == [1, 2]
    assert [e.body for e in repo.read_events("s1", from_seq=2)] == [b"b"]
    assert repo.sessions() == [("s1", "answer", 2, None), ("s2", "created", 1, None)]
