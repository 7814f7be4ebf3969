"""A consistent copy of a data folder's database taken while the fleet writes to it, and putting
one back.

:func:`backup` copies the database with SQLite's online backup API in one step: it reads one
snapshot (a read transaction of the WAL database), so the copy holds every transaction committed
before it began and none after, while spec_store and the learner go on writing. The copy is one
self-contained file (journal mode DELETE, no ``-wal`` beside it), checked with
``PRAGMA integrity_check``, readable by this user only, and appears under its name only when it is
complete. :func:`restore` copies such a file back over the folder's database the same way, after
checking it, and keeps the database it replaces beside it.
"""

from __future__ import annotations

import os
import sqlite3
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from services.spec_store.repository import DATABASE, refuse_newer
from shared.errors import InvalidInput

__all__ = ["Copied", "backup", "restore"]


@dataclass(frozen=True)
class Copied:
    """What a backup or restore copied: the database's schema version, its specs (ids), its
    sessions and its size in bytes; ``kept``: where a restore put the database it replaced."""

    schema_version: int
    specs: int
    sessions: int
    size: int
    kept: Path | None = None

    def summary(self) -> str:
        return (
            f"{self.specs} spec(s), {self.sessions} session(s), {self.size / 2**20:.1f} MiB,"
            f" schema version {self.schema_version}"
        )


def _open_existing(path: Path, field: str) -> sqlite3.Connection:
    """A connection to the SQLite file at ``path``, which must exist (nothing is created)."""
    if not path.is_file():
        raise InvalidInput(field, f"a prefleet database file ({DATABASE} of a data folder, or a backup)", str(path))
    try:
        return sqlite3.connect(f"{path.resolve().as_uri()}?mode=rw", uri=True, timeout=30, isolation_level=None)
    except sqlite3.Error as exc:
        raise InvalidInput(field, f"a file this user can read and write ({exc})", str(path)) from None


def _checked(db: sqlite3.Connection, path: Path, field: str, *, readable: bool = True) -> tuple[int, int, int]:
    """The schema version, specs and sessions of a prefleet database, refused naming ``field``
    unless it is intact and (``readable``) of a schema version this prefleet reads."""
    try:
        version = int(db.execute("PRAGMA user_version").fetchone()[0])
        problems = [r[0] for r in db.execute("PRAGMA integrity_check(5)")]
    except sqlite3.DatabaseError as exc:
        raise InvalidInput(field, f"a prefleet database ({exc})", str(path)) from None
    if problems != ["ok"]:
        raise InvalidInput(field, f"an intact database (integrity check: {'; '.join(problems)})", str(path))
    if version == 0:
        raise InvalidInput(field, "a prefleet database (this SQLite file has no prefleet schema)", str(path))
    if readable:
        refuse_newer(version, path, field)
    specs = db.execute("SELECT COUNT(DISTINCT spec_id) FROM spec_versions").fetchone()[0]
    sessions = db.execute("SELECT COUNT(DISTINCT session_id) FROM events").fetchone()[0]
    return version, int(specs), int(sessions)


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def backup(folder: Path, target: Path) -> Copied:
    """Copy ``folder``'s database to ``target`` (a file that does not exist yet), consistent while
    the fleet writes to it.

    Raises
    ------
    InvalidInput
        Naming ``--data-dir`` (no prefleet database there) or ``--to`` (an existing file, a
        folder that does not exist or that this user cannot write).
    """
    if target.exists():
        raise InvalidInput("--to", "a file that does not exist yet (a backup never replaces one)", str(target))
    if not target.parent.is_dir():
        raise InvalidInput("--to", "a file in an existing folder", str(target))
    source = _open_existing(folder / DATABASE, "--data-dir")
    partial = target.with_name(f".{target.name}.partial")
    try:
        old_mask = os.umask(0o077)  # session logs and authors: this user's only
        try:
            copy = sqlite3.connect(partial, isolation_level=None)
        finally:
            os.umask(old_mask)
        try:
            source.backup(copy)  # every page in one step: one snapshot, writers not held up
            copy.execute("PRAGMA journal_mode=DELETE")  # one file, no -wal to carry along
            copied = _checked(copy, folder / DATABASE, "--data-dir", readable=False)  # a copy of any version
        finally:
            copy.close()
        _sync(partial)
        partial.replace(target)
    except sqlite3.Error as exc:
        raise InvalidInput("--to", f"a file this user can write ({exc})", str(target)) from None
    finally:
        source.close()
        partial.unlink(missing_ok=True)
    return Copied(*copied, target.stat().st_size)


def restore(source: Path, folder: Path) -> Copied:
    """Put the backup ``source`` back as ``folder``'s database; the database it replaces, if any,
    is kept beside it as ``prefleet.sqlite3.before-restore-<UTC time>``. No fleet may run on the
    folder meanwhile (the caller holds its locks).

    Raises
    ------
    InvalidInput
        Naming ``--from``: no such file, not an intact prefleet database, or one a newer prefleet
        wrote. Nothing in ``folder`` has changed then.
    """
    src = _open_existing(source, "--from")
    try:
        checked = _checked(src, source, "--from")
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / DATABASE
        kept = None
        if path.exists():
            stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
            kept = folder / f"{DATABASE}.before-restore-{stamp}"
            backup(folder, kept)
        old_mask = os.umask(0o077)
        try:
            dest = sqlite3.connect(path, isolation_level=None)
        finally:
            os.umask(old_mask)
        try:
            src.backup(dest)  # page by page inside the destination's own transaction and WAL
            dest.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            dest.close()
    finally:
        src.close()
    return Copied(*checked, path.stat().st_size, kept)
