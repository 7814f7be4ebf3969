"""``prefleet learn --candidates``: tables, CSV and PNG from a candidate file; bad files name the array.

A reward file with negative rewards (tests/shared/experiments/test_peers.py makes such sets) runs
through every strategy, and no error it prints is negative.
"""

import csv
from pathlib import Path

import numpy as np
import pytest

from services.cli import main
from shared.experiments.peers import public_style_set
from shared.learning.probabilistic.candidates import save_candidates
from shared.learning.probabilistic.learners import STRATEGIES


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
    assert "30 distinct candidates (tolerance 0.001), D = 3" in text
    assert "regret: iteration" in text and "merr: iteration" in text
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


def reward_file(tmp_path: Path) -> Path:
    f, w = public_style_set(80, 3, near_duplicates=6, rng=np.random.default_rng(1), cloud=4000)
    assert (f < 0).any() and (f.min(axis=1) < 0).mean() > 0.3
    path = tmp_path / "rewards.npz"
    save_candidates(path, f, w, sense="reward", prior="sphere")
    return path


def table_rows(text: str) -> list[list[float]]:
    """The numeric rows of the printed tables: iteration, weight error mean/median, alignment, path error
    mean/median, relative reward, P(correct), coin flips (%)."""
    rows = []
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 9 and parts[0].isdigit():
            rows.append([float(x.rstrip("%")) for x in parts])
    return rows


def test_a_reward_file_runs_through_every_strategy_and_no_printed_error_is_negative(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, out = reward_file(tmp_path), tmp_path / "out"
    argv = ["learn", "--candidates", str(path), "--strategy", ",".join(STRATEGIES), "--users", "file"]
    assert main([*argv, "--beta", "5", "--iterations", "3", "--trials", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "features are rewards" in text and "difference c - c* = R* - R" in text and "unit sphere" in text
    rows = table_rows(text)
    assert len(rows) == len(STRATEGIES) * 3
    for it, we_mean, we_med, al, pe_mean, pe_med, rr, pc, _ in rows:
        assert min(we_mean, we_med, pe_mean, pe_med) >= 0 and 0 <= rr <= 1 and -1 <= al <= 1 and 0.5 <= pc <= 1, it
    lines = list(csv.DictReader((out / "sessions.csv").open()))
    assert all(float(r["path_error"]) >= 0 and r["error_form"] == "difference" for r in lines)


def test_the_ratio_form_on_negative_rewards_is_refused_naming_candidate_and_weight(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = reward_file(tmp_path)
    argv = ["learn", "--candidates", str(path), "--strategy", "regret", "--regret-form", "ratio"]
    assert main([*argv, "--iterations", "2", "--trials", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "candidate" in err and "under weight" in err and "positive optimal cost" in err


def test_users_outside_the_prior_are_refused_with_their_index(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = reward_file(tmp_path)
    users = tmp_path / "users.npy"
    np.save(users, np.array([[0.6, 0.8, 0.0], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0]]))  # row 1 is off the sphere
    argv = ["learn", "--candidates", str(path), "--users", str(users), "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    assert "users[1]" in capsys.readouterr().err
    ball = ["--prior", "ball", "--iterations", "1", "--trials", "3", "--out", str(tmp_path / "b")]
    assert main([*argv[:-2], *ball]) == 0


def test_learn_gives_merr_the_logistic_model_with_the_users_beta(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    path = tmp_path / "c.npz"
    save_candidates(path, rng.uniform(0.1, 1.0, (30, 3)))
    argv = ["learn", "--candidates", str(path), "--strategy", "merr", "--beta", "5", "--iterations", "4"]
    outs = {}
    for model in ("accuracy", "logistic"):
        outs[model] = tmp_path / model
        assert main([*argv, "--trials", "3", "--model", model, "--out", str(outs[model])]) == 0
    constant = (outs["accuracy"] / "sessions.csv").read_text()
    assert constant != (outs["logistic"] / "sessions.csv").read_text()  # another posterior and other queries
