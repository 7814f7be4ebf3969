"""Each way of measuring a violation has its unit; the default is one of them."""

from __future__ import annotations

from shared.rules.measure import DEFAULT_MODE, MODES, UNITS


def test_every_mode_has_a_unit_of_seconds_per_unit_of_its_feature() -> None:
    assert MODES == ("count", "time", "length")
    assert set(UNITS) == set(MODES)
    assert all(unit.startswith("s per ") for unit in UNITS.values())
    assert UNITS["time"] == "s per s of violation" and UNITS["length"] == "s per m of violation"


def test_the_default_measures_time() -> None:
    assert DEFAULT_MODE == "time" and DEFAULT_MODE in MODES
