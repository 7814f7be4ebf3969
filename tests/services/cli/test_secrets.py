"""``prefleet secrets``: what it says it wrote is what is in the folder."""

from __future__ import annotations

import json
import os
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


def test_a_rotation_keeps_where_the_router_listens(tmp_path: Path) -> None:
    """A rotation without --listen wrote router.json5 for tls/0.0.0.0:7447 whatever init had said,
    so a router run from it listened on every interface after the first rotation."""
    folder = tmp_path / "secrets"
    _secrets("init", "--dir", str(folder), "--router-host", "10.0.0.5", "--listen", "tls/10.0.0.5:7447")

    def listens() -> list[str]:
        text = (folder / "router.json5").read_text()
        doc = json.loads(text[text.index("\n") + 1 :])  # after the comment line
        return list(doc["listen"]["endpoints"])

    assert listens() == ["tls/10.0.0.5:7447"]
    for how in ("--passwords", "--certificates", "--ca"):
        assert "bus.json" not in _written(_secrets("rotate", "--dir", str(folder), how))
        assert listens() == ["tls/10.0.0.5:7447"], how
    assert "bus.json" in _written(_secrets("rotate", "--dir", str(folder), "--listen", "tls/10.0.0.6:7447"))
    assert listens() == ["tls/10.0.0.6:7447"]
    assert json.loads((folder / "bus.json").read_text())["listen"] == ["tls/10.0.0.6:7447"]  # prefleet router's too


def test_output_to_a_reader_that_went_away_is_no_traceback(tmp_path: Path) -> None:
    """`prefleet secrets init ... | head -1` ended with a BrokenPipeError traceback."""
    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line
    try:
        argv = ["secrets", "init", "--dir", str(tmp_path / "s"), "--router-host", "127.0.0.1"]
        command = [sys.executable, "-m", "services.cli", *argv]
        done = subprocess.run(command, check=False, stdout=write, stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write)
    assert done.returncode == 141 and done.stderr == "", done.stderr
    assert (tmp_path / "s" / "bus.json").exists()  # what it was asked to do was done


def test_init_again_keeps_the_robot_groups_and_endpoints_unless_told(tmp_path: Path) -> None:
    """Running init again (to add a router host, say) put the robot groups back to robot-1..3, so
    the robots of the first init dropped out of the access rules at the next router restart."""
    folder = tmp_path / "secrets"
    first = ("--robots", "agv=agv-1,agv-2", "--listen", "tls/10.0.0.5:7447")
    _secrets("init", "--dir", str(folder), "--router-host", "10.0.0.5", *first)
    _secrets("init", "--dir", str(folder), "--router-host", "10.0.0.5", "--router-host", "router.site")
    manifest = json.loads((folder / "bus.json").read_text())
    assert manifest["robot_groups"] == {"agv": ["agv-1", "agv-2"]} and manifest["listen"] == ["tls/10.0.0.5:7447"]
    assert manifest["router_hosts"] == ["10.0.0.5", "router.site"]
    _secrets("init", "--dir", str(folder), "--router-host", "10.0.0.5", "--robots", "agv=agv-3")
    assert json.loads((folder / "bus.json").read_text())["robot_groups"] == {"agv": ["agv-3"]}  # told again
