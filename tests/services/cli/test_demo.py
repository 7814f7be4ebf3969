from pathlib import Path

import pytest

from services.cli import main


def test_demo_plans_and_writes_a_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--tasks", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "lattice:" in out and "states" in out and "task time ratio" in out
    png = tmp_path / "demo-warehouse.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [line for line in out.splitlines() if "->" in line.split(" ")[0]]
    assert len(rows) == 2


def test_demo_refuses_a_bad_task_count(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as err:
        main(["demo", "--tasks", "0"])
    assert err.value.code == 2
    assert "--tasks" in capsys.readouterr().err
