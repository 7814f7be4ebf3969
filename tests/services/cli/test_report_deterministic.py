"""The Table 4.3 writer of the deterministic experiment report: means per cell, band count, P0 beaten."""

from __future__ import annotations

import csv
from pathlib import Path

from services.cli import report_deterministic as rd
from shared.experiments.deterministic import Trial


def _trial(converged: int | None, improvement: float, error0: float) -> Trial:
    return Trial(
        "minSearch",
        5,
        errors_best=[error0 / 2, 0.0],
        costs_best=[2.0, 1.0],
        plans=10,
        seconds_per_weight=[0.01, 0.03],
        converged_at=converged,
        improvement=improvement,
        error0=error0,
    )


def test_table_4_3_means_band_and_share_beating_p0(tmp_path: Path) -> None:
    pairs = [
        {"n": 5, "lambda": 0.005, "trial": 0, "minSearch": _trial(6, 20.0, 0.3)},
        {"n": 5, "lambda": 0.005, "trial": 1, "minSearch": _trial(None, 0.0, 0.0)},
        {"n": 5, "lambda": 0.05, "trial": 0, "minSearch": _trial(4, 10.0, 0.2)},
    ]
    report: list[str] = []
    rd.table_4_3(tmp_path, "site, designed rules", pairs, report)
    rows = list(csv.DictReader((tmp_path / "site-designed-rules-table-4-3.csv").open()))
    assert [r["lambda"] for r in rows] == ["0.005", "0.05"]
    first = rows[0]
    assert float(first["I"]) == (6 + rd.J) / 2  # a trial that never converged counts J
    assert float(first["dC_percent"]) == 10.0
    assert float(first["p0_optimal_percent"]) == 50.0
    assert float(first["thesis_dC"]) == 24.9
    text = "\n".join(report)
    assert "band: 1 of 2" in text  # (5, 0.005) has I = 18 > 12; (5, 0.05) has I = 4, Delta C = 10
    assert "beats P0 in 66.7% of the trials" in text
