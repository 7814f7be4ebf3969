"""``prefleet experiment corrections`` end to end on a tiny budget: every section, figure and CSV is written."""

from pathlib import Path

from services.cli import main
from services.cli.experiment_corrections import _reach


def test_the_report_has_every_figure_and_table(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    argv = ["experiment", "corrections", "--correction-trials", "1", "--correction-iterations", "2"]
    assert main([*argv, "--unified-sessions", "1", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    for heading in ("### Figure 9.3", "### Figure 9.4", "### Figure 9.5", "### 10.2", "## How this differs"):
        assert heading in report
    for fig in ("figure-9-3", "figure-9-4", "figure-9-5", "unified"):
        assert f"{fig}.png" in report and (out / f"{fig}.png").stat().st_size > 5000
    for label in (
        "lambda=0 ",
        "lambda=0.99",
        "naive",
        "QP lambda=0.5",
        "optimal user",
        "uniform user",
        "QP lambda=0.5, revisiting",
    ):
        assert f"| {label.strip()}" in report
    assert len((out / "trials.csv").read_text().splitlines()) == 1 + 7 * 1 * 3  # 7 configurations, iterations 0..2
    assert len((out / "unified.csv").read_text().splitlines()) == 1 + 2 * 3
    assert "nan" not in report


def test_sessions_that_never_reach_the_target_are_counted_apart() -> None:
    assert _reach([1, 3, None, 2]) == "2 / 2.0 (1 of 4 never)"
    assert _reach([4, 4]) == "4 / 4.0"
    assert _reach([None]) == "never"
