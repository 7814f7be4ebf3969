from pathlib import Path

import numpy as np
import pytest

from shared.errors import FormatError
from shared.maps.pgm import read_pgm, write_pgm


def test_plain_pgm_with_comments(tmp_path: Path) -> None:
    p = tmp_path / "a.pgm"
    p.write_bytes(b"P2\n# made by hand\n3 2\n# maxval next\n15\n0 15 5\n10 0 15\n")
    img = read_pgm(p)
    assert img.shape == (2, 3)
    assert img[0].tolist() == [0.0, 255.0, 85.0]


def test_binary_pgm_round_trip_and_16_bit(tmp_path: Path) -> None:
    img = np.array([[0, 128, 255], [7, 8, 9]], dtype=np.uint8)
    write_pgm(tmp_path / "b.pgm", img)
    assert read_pgm(tmp_path / "b.pgm").tolist() == img.astype(float).tolist()
    raw = np.array([[0, 65535]], dtype=">u2").tobytes()
    (tmp_path / "c.pgm").write_bytes(b"P5 2 1 65535\n" + raw)
    assert read_pgm(tmp_path / "c.pgm").tolist() == [[0.0, 255.0]]


@pytest.mark.parametrize(
    ("content", "where", "expected"),
    [
        (b"P6\n1 1\n255\n\x00", "line 1", "magic"),
        (b"P5\n2 2\n255\n\x00\x00", "raster", "bytes"),
        (b"P2\n2 1\n255\n1 x\n", "line 4", "integer"),
        (b"P2\n2 1\n10\n1 11\n", "raster", "maxval"),
        (b"P2\n2 1\n", "line 3", "integers"),
        (b"P2\n0 1\n255\n", "width/height", "positive"),
    ],
)
def test_malformed_pgm_names_the_place(tmp_path: Path, content: bytes, where: str, expected: str) -> None:
    p = tmp_path / "bad.pgm"
    p.write_bytes(content)
    with pytest.raises(FormatError) as err:
        read_pgm(p)
    assert err.value.path == str(p)
    assert where in err.value.location
    assert expected in err.value.expected


def test_a_large_plain_pgm_is_read_whole_and_errors_name_their_line(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (400, 500))
    rows = [" ".join(str(v) for v in row) for row in img]
    p = tmp_path / "big.pgm"
    p.write_bytes(("P2\n# a comment\n500 400\n255\n" + "\n".join(rows) + "\n").encode())
    assert np.array_equal(read_pgm(p), img.astype(np.float64))
    rows[-1] = rows[-1][:-3] + " 1x"
    p.write_bytes(("P2\n500 400\n255\n" + "\n".join(rows) + "\n").encode())
    with pytest.raises(FormatError) as err:
        read_pgm(p)
    assert err.value.location == "line 403" and err.value.got == "'1x'"


def test_a_pgm_over_the_pixel_limit_is_refused_before_its_raster(tmp_path: Path) -> None:
    from shared.errors import TooLarge
    from shared.limits import Limits

    p = tmp_path / "wide.pgm"
    p.write_bytes(b"P5\n70000 70000\n255\n\x00")
    with pytest.raises(TooLarge):
        read_pgm(p, limits=Limits(map_cells=10_000))
