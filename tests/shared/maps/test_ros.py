import filecmp
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from shared.errors import FormatError
from shared.maps.grid import OCCUPIED, UNKNOWN, OccupancyGrid
from shared.maps.ros import load_ros_map, save_ros_map
from shared.sites.depot import DEPOT_DIR
from tests.conftest import REFERENCE_DEPOT

YAML = "image: m.pgm\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"


def write_map(tmp_path: Path, pixels: list[list[int]], yaml_text: str = YAML) -> Path:
    (tmp_path / "m.pgm").write_bytes(
        f"P5 {len(pixels[0])} {len(pixels)} 255\n".encode() + bytes(v for row in pixels for v in row)
    )
    (tmp_path / "m.yaml").write_text(yaml_text)
    return tmp_path / "m.yaml"


def test_trinary_thresholds_and_row_order(tmp_path: Path) -> None:
    # top image row: black (occupied), white (free); bottom row: mid grey (unknown), white
    g = load_ros_map(write_map(tmp_path, [[0, 254], [205, 255]]))
    assert g.cells.tolist() == [[UNKNOWN, 0], [OCCUPIED, 0]]
    assert g.resolution == 0.5 and g.origin == (1.0, -2.0)


def test_scale_mode_and_negate(tmp_path: Path) -> None:
    text = YAML.replace("occupied_thresh: 0.65", "occupied_thresh: 1.0").replace(
        "free_thresh: 0.196", "free_thresh: 0.0"
    )
    g = load_ros_map(write_map(tmp_path, [[127, 191, 255, 0]], text + "mode: scale\n"))
    assert g.cells.tolist() == [[50, 25, 0, 100]]  # Nav2 speed mask: 50 % and 75 % limits; black 100
    g = load_ros_map(write_map(tmp_path, [[0, 255]], YAML + "negate: 1\n".replace("negate: 1", "") + ""))
    neg = load_ros_map(write_map(tmp_path, [[0, 255]], YAML.replace("negate: 0", "negate: 1")))
    assert g.cells.tolist() == [[OCCUPIED, 0]] and neg.cells.tolist() == [[0, OCCUPIED]]


def test_png_with_transparency_in_scale_mode(tmp_path: Path) -> None:
    rgba = np.array([[[0, 0, 0, 255], [255, 255, 255, 0]]], dtype=np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(YAML.replace("m.pgm", "m.png") + "mode: scale\n")
    assert load_ros_map(tmp_path / "m.yaml").cells.tolist() == [[OCCUPIED, UNKNOWN]]


def test_save_then_load_round_trips(tmp_path: Path) -> None:
    cells = np.array([[0, 100, -1], [0, 0, 100]], dtype=np.int8)
    g = OccupancyGrid(cells, 0.05, (2.5, -1.0))
    back = load_ros_map(save_ros_map(g, tmp_path / "out.yaml"))
    assert back.cells.tolist() == cells.tolist()
    assert back.resolution == 0.05 and back.origin == (2.5, -1.0)
    assert back.content_hash() == g.content_hash()


@pytest.mark.parametrize(
    ("yaml_text", "location", "expected"),
    [
        ("image: m.pgm\nresolution: [", "line", "valid YAML"),
        ("- a\n- b\n", "document", "mapping"),
        ("resolution: 0.5\norigin: [0, 0, 0]\n", "image", "image file"),
        ("image: m.pgm\norigin: [0, 0, 0]\n", "resolution", "required"),
        ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution", "positive"),
        ("image: m.pgm\nresolution: 1\norigin: [0, 0]\n", "origin", "three"),
        ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0.5]\n", "origin[2]", "yaw 0"),
        ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nmode: fancy\n", "mode", "trinary"),
        ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 2\n", "negate", "0 or 1"),
        ("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nfree_thresh: 0.9\n", "free_thresh", "<="),
        ("image: nope.pgm\nresolution: 1\norigin: [0, 0, 0]\n", "image", "exists"),
    ],
)
def test_malformed_yaml_is_refused_naming_file_and_field(
    tmp_path: Path, yaml_text: str, location: str, expected: str
) -> None:
    path = write_map(tmp_path, [[255]], yaml_text)
    with pytest.raises(FormatError) as err:
        load_ros_map(path)
    assert err.value.path == str(path)
    assert location in (err.value.location or "")
    assert expected in (err.value.expected or "")


def test_broken_png_is_refused(tmp_path: Path) -> None:
    (tmp_path / "m.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    (tmp_path / "m.yaml").write_text(YAML.replace("m.pgm", "m.png"))
    with pytest.raises(FormatError, match=r"m\.png"):
        load_ros_map(tmp_path / "m.yaml")


def test_real_depot_map_imports() -> None:
    g = load_ros_map(DEPOT_DIR / "depot.yaml")
    assert g.cells.shape == (307, 604) and g.resolution == 0.05
    free, occupied = int((g.cells == 0).sum()), int((g.cells == OCCUPIED).sum())
    assert free + occupied == g.cells.size and occupied > 1000 and free > 100_000
    speed = load_ros_map(DEPOT_DIR / "depot_speed.yaml")
    assert {0, 25, 50}.issubset(set(np.unique(speed.cells).tolist()))


@pytest.mark.skipif(not REFERENCE_DEPOT.exists(), reason="reference data folder not beside the checkout")
def test_bundled_depot_is_an_unmodified_copy() -> None:
    for f in REFERENCE_DEPOT.iterdir():
        assert filecmp.cmp(f, DEPOT_DIR / f.name, shallow=False), f.name


def test_a_map_yaml_with_aliases_or_too_long_is_refused(tmp_path: Path) -> None:
    from shared.errors import TooLarge
    from shared.limits import Limits
    from shared.maps.ros import read_ros_meta

    bomb = tmp_path / "bomb.yaml"
    bomb.write_text('a: &a ["l", "l"]\nb: &b [*a, *a]\nimage: *b\nresolution: 1\norigin: [0, 0, 0]\n')
    with pytest.raises(FormatError, match="aliases"):
        read_ros_meta(bomb)
    long = tmp_path / "long.yaml"
    long.write_text("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\n# " + "c" * 200 + "\n")
    with pytest.raises(TooLarge):
        read_ros_meta(long, limits=Limits(yaml_bytes=100))


def test_an_image_over_the_pixel_limit_is_refused_from_its_header(tmp_path: Path) -> None:
    from PIL import Image

    from shared.errors import TooLarge
    from shared.limits import Limits
    from shared.maps.ros import load_ros_map

    Image.new("L", (40, 30), 255).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    assert load_ros_map(tmp_path / "m.yaml").cells.shape == (30, 40)
    with pytest.raises(TooLarge, match="pixels"):
        load_ros_map(tmp_path / "m.yaml", limits=Limits(map_cells=1000))
