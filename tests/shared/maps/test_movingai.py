from pathlib import Path

import pytest

from shared.errors import FormatError
from shared.maps.grid import OCCUPIED
from shared.maps.movingai import format_movingai, load_movingai, parse_movingai

SAMPLE = "type octile\nheight 3\nwidth 4\nmap\n.@..\n..T.\n....\n"


def test_parse_marks_blocked_cells_with_top_row_first() -> None:
    g = parse_movingai(SAMPLE, resolution=0.5)
    assert g.rows == 3 and g.cols == 4 and g.resolution == 0.5
    assert g.cells[2, 1] == OCCUPIED  # '@' on the first (top) line
    assert g.cells[1, 2] == OCCUPIED  # 'T'
    assert int((g.cells == OCCUPIED).sum()) == 2


def test_round_trip_through_a_file(tmp_path: Path) -> None:
    path = tmp_path / "arena.map"
    path.write_text(SAMPLE.replace("T", "@"))
    g = load_movingai(path)
    assert format_movingai(g) == SAMPLE.replace("T", "@")
    assert g.name == "arena"


@pytest.mark.parametrize(
    ("text", "location", "expected"),
    [
        ("type grid\nheight 1\nwidth 1\nmap\n.\n", "line 1", "octile"),
        ("type octile\nwidth 1\nheight 1\nmap\n.\n", "line 2", "height"),
        ("type octile\nheight x\nwidth 1\nmap\n.\n", "line 2-3", "integer"),
        ("type octile\nheight 2\nwidth 2\nmap\n..\n", "line 6", "2 map rows"),
        ("type octile\nheight 1\nwidth 3\nmap\n..\n", "line 5", "3 characters"),
        ("type octile\nheight 1\nwidth 3\nmap\n.x.\n", "line 5 column 2", "one of"),
        ("type octile\nheight 1\n", "line 3", "width"),
    ],
)
def test_malformed_maps_name_line_and_expectation(text: str, location: str, expected: str) -> None:
    with pytest.raises(FormatError) as err:
        parse_movingai(text, path="bad.map")
    assert err.value.path == "bad.map"
    assert err.value.location == location
    assert expected in err.value.expected
