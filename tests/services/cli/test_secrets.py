"""``prefleet secrets``: what it says it wrote is what is in the folder."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path


def _secrets(*args: str) -> str:
    done = subprocess.run(
        [sys.executable, "-m", "services.cli", "secrets", *args], check=True, capture_output=True, text=True, timeout=60
    )
    return done.stdout.splitlines()[0]


def _written(line: str) -> list[str]:
    match = re.fullmatch(r".*: (\d+) file\(s\) written \((.*)\)", line)
    assert match is not None, line
    names = match.group(2).split(", ")
    assert int(match.group(1)) == len(names)
    return names


def test_init_lists_every_file_it_writes(tmp_path: Path) -> None:
    folder = tmp_path / "secrets"
    line = _secrets("init", "--dir", str(folder), "--router-host", "127.0.0.1", "--robots", "robots=robot-1")
    assert sorted(_written(line)) == sorted(p.name for p in folder.iterdir())


def test_a_rotation_lists_the_files_it_replaced(tmp_path: Path) -> None:
    folder = tmp_path / "secrets"
    _secrets("init", "--dir", str(folder), "--router-host", "127.0.0.1")
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    names = _written(_secrets("rotate", "--dir", str(folder), "--passwords"))
    changed = sorted(n for n, data in before.items() if (folder / n).read_bytes() != data)
    assert sorted(names) == changed and "router.json5" in names and "passwords" in names
