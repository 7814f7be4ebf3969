"""``prefleet experiment probabilistic`` end to end on a tiny budget: every section, figure and CSV is written."""

from pathlib import Path

from services.cli import main


def test_the_report_has_every_section_and_figure(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    argv = ["experiment", "probabilistic", "--reps", "1", "--mobile-trials", "3", "--presample", "60"]
    assert main([*argv, "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    for heading in ("## Chapter 6", "## Chapter 7, *Mobile*", "## Thesis 10.3", "## 7.4.3", "## How this set-up"):
        assert heading in report
    for fig in ("6-1", "6-2", "6-3", "7-3", "7-4", "7-5", "10-3"):
        assert f"figure-{fig}.png" in report and (out / f"figure-{fig}.png").stat().st_size > 5000
    assert "| 1 | MERR | 18 |" in report  # 3 specs x 2 tasks x 3 user weights x 1 repetition
    lines = (out / "chapter-6.csv").read_text().splitlines()
    assert lines[0].startswith("experiment,cell,spec")
    assert len(lines) > 1 + 18 * 30
    assert len((out / "mobile.csv").read_text().splitlines()) == 1 + 2 * 3 * 10
