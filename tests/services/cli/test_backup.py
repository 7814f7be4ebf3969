"""``prefleet backup`` and ``prefleet restore`` on the command line: one line each, a fleet's folder
is not restored over."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from services.cli import main
from services.runtime import hold_folder
from services.spec_store.repository import DATABASE, SqliteRepository


def test_backup_and_restore_say_what_they_copied_and_restore_waits_for_the_fleet_to_stop(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "fleet"
    SqliteRepository(data / DATABASE).close()
    assert main(["backup", "--data-dir", str(data), "--to", str(tmp_path / "b.sqlite3")]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"backed up {data / DATABASE} to {tmp_path / 'b.sqlite3'}: 0 spec(s), 0 session(s)"), out

    lock = hold_folder(data, "--data-dir", "up")  # a fleet runs on it
    try:
        assert main(["restore", "--from", str(tmp_path / "b.sqlite3"), "--data-dir", str(data)]) == 2
    finally:
        os.close(lock)
    err = capsys.readouterr().err
    [line] = err.strip().splitlines()
    assert line.startswith(
        f"prefleet: error: --data-dir: expected a folder no other up uses (process {os.getpid()} runs on it: stop"
        " the fleet before restoring), got "
    ), err
    assert sorted(p.name for p in data.iterdir()) == [".up.lock", DATABASE]  # nothing was replaced

    assert main(["restore", "--from", str(tmp_path / "b.sqlite3"), "--data-dir", str(data)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"restored {tmp_path / 'b.sqlite3'} as {data / DATABASE}: 0 spec(s)"), lines
    assert lines[1].startswith(f"  the database it replaced is kept as {data / DATABASE}.before-restore-"), lines
    again = hold_folder(data, "--data-dir", "up")  # the restore let go of the folder
    os.close(again)
