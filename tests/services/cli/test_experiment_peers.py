"""``prefleet experiment peers`` end to end on a tiny budget: CSV, PNG and a report with the targets."""

from pathlib import Path

import numpy as np

from services.cli import main
from shared.experiments.peers import public_style_set
from shared.learning.probabilistic.candidates import save_candidates


def test_the_report_has_a_section_per_file_with_curves_and_targets(tmp_path: Path) -> None:
    f, w = public_style_set(60, 3, near_duplicates=4, rng=np.random.default_rng(2), cloud=3000)
    path = tmp_path / "small.npz"
    save_candidates(path, f, w, sense="reward")
    out = tmp_path / "peers"
    argv = ["experiment", "peers", "--candidates", str(path), "--trials", "2", "--iterations", "2"]
    assert main([*argv, "--betas", "1,5", "--samples", "50", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert f"## small: {f.shape[0] - 4} candidates, D = 3" in report and "4 dropped as equivalent" in report
    assert "| 5 | mvr |" in report and "| 1 | random |" in report and "Targets at beta 5, iteration 2" in report
    assert "--candidates" in report and "## How this set-up differs" in report
    assert (out / "small.png").stat().st_size > 5000
    lines = (out / "peers.csv").read_text().splitlines()
    assert lines[0].startswith("candidates,beta,strategy,trial,iteration,alignment,relative_reward")
    assert len(lines) == 1 + 2 * 7 * 2 * 2  # betas x strategies x trials x iterations


def test_merr_model_both_adds_the_thesis_constant_accuracy_rows_and_names_it_in_the_command(tmp_path: Path) -> None:
    f, w = public_style_set(40, 3, near_duplicates=2, rng=np.random.default_rng(4), cloud=2000)
    path = tmp_path / "small.npz"
    save_candidates(path, f, w, sense="reward")
    out = tmp_path / "peers"
    argv = ["experiment", "peers", "--candidates", str(path), "--trials", "1", "--iterations", "2", "--betas", "5"]
    assert main([*argv, "--samples", "30", "--merr-model", "both", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "| 5 | merr |" in report and "| 5 | merr (p_hat 0.9) |" in report and "--merr-model both" in report
    assert "the thesis' constant-accuracy MERR, which the protocol does not run: coin flips merr (p_hat 0.9)" in report
    assert "no strategy of the protocol above 10 % coin-flip queries" in report
