"""``prefleet import nav2 --speed`` refuses a mask that gives no speed limit (exit 2), naming ``--speed``."""

from __future__ import annotations

import pytest

from services.cli import main
from shared.sites.depot import DEPOT_DIR


def test_a_keepout_mask_given_as_speed_is_refused_with_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    d = DEPOT_DIR
    code = main(
        ["import", "nav2", "--map", str(d / "depot.yaml"), "--speed", str(d / "depot_keepout.yaml"), "--dry-run"]
    )
    out, err = capsys.readouterr()
    assert code == 2 and out == ""  # refused before anything is reported as converted
    assert err.startswith("prefleet: error: --speed: expected a Nav2 SpeedFilter mask") and "mode: scale" in err
    assert "a trinary mask (values 0,100)" in err


def test_the_depot_speed_mask_imports_its_zones(capsys: pytest.CaptureFixture[str]) -> None:
    d = DEPOT_DIR
    code = main(["import", "nav2", "--map", str(d / "depot.yaml"), "--speed", str(d / "depot_speed.yaml"), "--dry-run"])
    out, _ = capsys.readouterr()
    assert code == 0 and "13 rules (13 speed limit zone)" in out
