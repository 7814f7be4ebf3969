"""``prefleet robots``: which robots one process drives (``--ids`` or ``--prefix``/``--count``)."""

from __future__ import annotations

import argparse

import pytest

from services.robots.main import add_parser, robot_ids
from shared.errors import InvalidInput


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers(), "robots")
    return parser.parse_args(["robots", *argv])


def test_ids_name_one_robot_or_several_and_count_names_a_numbered_fleet() -> None:
    assert robot_ids(parse("--ids", "robot-7")) == ["robot-7"]
    assert robot_ids(parse("--ids", "agv-1, agv-2")) == ["agv-1", "agv-2"]
    assert robot_ids(parse("--count", "2", "--prefix", "dock")) == ["dock-1", "dock-2"]


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (("--ids", ","), "--ids"),
        (("--ids", "a,a"), "--ids"),
        (("--ids", "bad/id"), "--ids"),
        (("--count", "0"), "--count"),
    ],
)
def test_bad_robot_ids_are_refused_naming_the_flag(argv: tuple[str, ...], field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        robot_ids(parse(*argv))
    assert err.value.field == field
