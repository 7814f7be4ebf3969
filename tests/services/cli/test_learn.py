"""``prefleet learn --candidates``: tables, CSV and PNG from a candidate file; bad files name the array."""

import csv
from pathlib import Path

import numpy as np
import pytest

from services.cli import main
from shared.learning.probabilistic.candidates import save_candidates


def test_learn_on_a_file_writes_one_row_per_trial_and_iteration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rng = np.random.default_rng(0)
    path = tmp_path / "c.npz"
    save_candidates(path, rng.uniform(0.1, 1.0, (30, 3)))
    out = tmp_path / "out"
    argv = ["learn", "--candidates", str(path), "--strategy", "regret,merr", "--user", "boltzmann", "--beta", "8"]
    code = main([*argv, "--iterations", "4", "--trials", "3", "--seed", "5", "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "30 distinct candidates, D = 3" in text and "regret: iteration" in text and "merr: iteration" in text
    rows = list(csv.DictReader((out / "sessions.csv").open()))
    assert len(rows) == 2 * 3 * 4
    assert {r["strategy"] for r in rows} == {"regret", "merr"}
    assert all(float(r["path_error"]) >= -1e-9 for r in rows)
    assert (out / "errors.png").stat().st_size > 1000
    again = tmp_path / "again"
    assert main([*argv, "--iterations", "4", "--trials", "3", "--seed", "5", "--out", str(again)]) == 0
    assert (again / "sessions.csv").read_text() == (out / "sessions.csv").read_text()  # seeded


def test_a_bad_file_is_an_error_naming_the_array(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, feature=np.ones((3, 2)))
    assert main(["learn", "--candidates", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "features" in capsys.readouterr().err
