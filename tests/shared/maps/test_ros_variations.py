"""The depot map written as other tools write map_server files reads as the same map.

Each variation (``negate: 1`` with the image inverted, ``mode: scale``, plain PGM with comments,
another maxval, 16-bit samples, PNG grey/RGB/RGBA/16-bit, an absolute image path) gives the same
cells as ``depot.yaml``; what Nav2's map_server reads otherwise (scale mode's 0..100 range, a
semi-transparent pixel, alpha in trinary mode, raw levels of a rescaled image) reads the same here.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from shared.errors import FormatError
from shared.maps.grid import OCCUPIED, UNKNOWN
from shared.maps.ros import load_ros_map
from shared.sites.depot import DEPOT_DIR
from tests.shared.sites.nav2_files import Pixels, depot_pixels, write_p2, write_p5, write_yaml

DEPOT = load_ros_map(DEPOT_DIR / "depot.yaml")


def _png(mode: str) -> Callable[[Path, Pixels], str]:
    def write(folder: Path, px: Pixels) -> str:
        if mode == "I;16":
            Image.fromarray((px * 257).astype(np.uint16)).save(folder / "m.png")
        elif mode == "L":
            Image.fromarray(px.astype(np.uint8)).save(folder / "m.png")
        else:
            channels = [px] * 3 + ([np.full_like(px, 255)] if mode == "RGBA" else [])
            Image.fromarray(np.stack(channels, axis=-1).astype(np.uint8), mode).save(folder / "m.png")
        return "m.png"

    return write


VARIATIONS: dict[str, tuple[Callable[[Path, Pixels], str], dict[str, object]]] = {
    "negate 1, image inverted": (lambda d, px: write_p5(d / "m.pgm", 255 - px).name, {"negate": 1}),
    "mode scale": (lambda d, px: write_p5(d / "m.pgm", px).name, {"mode": "scale"}),
    "P2 with comments": (lambda d, px: write_p2(d / "m.pgm", px).name, {}),
    "P2 maxval 1023": (lambda d, px: write_p2(d / "m.pgm", np.rint(px * 1023 / 255).astype(np.int64), 1023).name, {}),
    "P5 16-bit": (lambda d, px: write_p5(d / "m.pgm", px * 257, 65535).name, {}),
    "PNG grey": (_png("L"), {}),
    "PNG RGB": (_png("RGB"), {}),
    "PNG RGBA opaque": (_png("RGBA"), {}),
    "PNG 16-bit grey": (_png("I;16"), {}),
}


@pytest.mark.parametrize("variation", sorted(VARIATIONS))
def test_a_variation_of_the_depot_map_reads_as_the_same_cells(tmp_path: Path, variation: str) -> None:
    write, fields = VARIATIONS[variation]
    image = write(tmp_path, depot_pixels("depot.pgm"))
    grid = load_ros_map(write_yaml(tmp_path / "m.yaml", image, **fields))
    assert np.array_equal(grid.cells, DEPOT.cells)
    assert grid.resolution == DEPOT.resolution and grid.origin == DEPOT.origin


def test_an_absolute_image_path_is_read_from_there(tmp_path: Path) -> None:
    (tmp_path / "images").mkdir()
    image = write_p5(tmp_path / "images" / "depot.pgm", depot_pixels("depot.pgm"))
    grid = load_ros_map(write_yaml(tmp_path / "m.yaml", str(image)))
    assert np.array_equal(grid.cells, DEPOT.cells)


def _thresholds(tmp_path: Path, image: str, **fields: object) -> list[list[int]]:
    cells: list[list[int]] = load_ros_map(write_yaml(tmp_path / "m.yaml", image, **fields)).cells.tolist()
    return cells


def test_scale_mode_spans_0_to_100_as_in_nav2(tmp_path: Path) -> None:
    # occupancy 0.898 -> rint(89.8) = 90 (a 10 % limit in a speed mask), black -> 100
    write_p5(tmp_path / "m.pgm", np.array([[26, 0, 255]]))
    assert _thresholds(tmp_path, "m.pgm", mode="scale", occupied_thresh=1.0, free_thresh=0.0) == [[90, 100, 0]]


def test_a_semi_transparent_pixel_is_unknown_in_scale_mode(tmp_path: Path) -> None:
    rgba = np.array([[[0, 0, 0, 255], [0, 0, 0, 128], [255, 255, 255, 254]]], dtype=np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "m.png")
    assert _thresholds(tmp_path, "m.png", mode="scale") == [[OCCUPIED, UNKNOWN, UNKNOWN]]


def test_trinary_mode_averages_alpha_with_the_colour_as_nav2_does(tmp_path: Path) -> None:
    # a transparent white pixel has shade (3 * 255 + 0) / 4: occupancy 0.25, between the thresholds
    rgba = np.array([[[255, 255, 255, 0], [255, 255, 255, 255], [0, 0, 0, 255]]], dtype=np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "m.png")
    assert _thresholds(tmp_path, "m.png", free_thresh=0.196) == [[UNKNOWN, 0, OCCUPIED]]


def test_raw_mode_rounds_a_rescaled_level_before_its_range_check(tmp_path: Path) -> None:
    # 394 of maxval 1000 is level 100.47: Nav2 rounds it to 100 (occupied), not unknown
    write_p2(tmp_path / "m.pgm", np.array([[394, 200, 404]]), 1000)
    assert _thresholds(tmp_path, "m.pgm", mode="raw") == [[100, 51, UNKNOWN]]


def test_16_bit_png_levels_are_scaled_not_clipped(tmp_path: Path) -> None:
    # 205 * 257 is map_saver's unknown grey; clipped to 8 bits it would read as free
    Image.fromarray(np.array([[205 * 257, 100 * 257, 65535, 0]], dtype=np.uint16)).save(tmp_path / "m.png")
    assert _thresholds(tmp_path, "m.png", free_thresh=0.196) == [[UNKNOWN, UNKNOWN, 0, OCCUPIED]]


def test_a_floating_point_image_is_refused_naming_its_pixels(tmp_path: Path) -> None:
    Image.fromarray(np.array([[0.0, 1000.0]], dtype=np.float32)).save(tmp_path / "m.tiff")
    with pytest.raises(FormatError) as err:
        load_ros_map(write_yaml(tmp_path / "m.yaml", "m.tiff"))
    assert err.value.location == "pixels" and err.value.got == "'F'"
    assert err.value.expected == "an 8-bit or 16-bit grey, RGB or palette image"


def test_numbers_yaml_1_1_reads_as_strings_are_numbers(tmp_path: Path) -> None:
    # a C++ map saver writes 5e-02 and 3e-05 without a dot; a hand-written file may quote a number
    write_p5(tmp_path / "m.pgm", depot_pixels("depot.pgm"))
    text = "image: m.pgm\nresolution: 5e-02\norigin: [-1.5E+01, 3e-05, 1e-17]\nnegate: 0\n"
    (tmp_path / "m.yaml").write_text(text + 'occupied_thresh: "0.65"\nfree_thresh: .25\n', encoding="utf-8")
    grid = load_ros_map(tmp_path / "m.yaml")
    assert grid.resolution == 0.05 and grid.origin == (-15.0, 3e-05)
    assert np.array_equal(grid.cells, DEPOT.cells)
    (tmp_path / "m.yaml").write_text(text.replace("5e-02", "5e-02m"), encoding="utf-8")
    with pytest.raises(FormatError) as err:
        load_ros_map(tmp_path / "m.yaml")
    assert (err.value.location, err.value.expected, err.value.got) == ("resolution", "a finite number", "'5e-02m'")


def test_the_depot_in_raw_mode_and_at_0_1_m_reads_as_its_cells(tmp_path: Path) -> None:
    raw = np.where(DEPOT.cells[::-1] == OCCUPIED, 100, 0)  # raw: the image holds the cell values
    write_p5(tmp_path / "r.pgm", raw)
    assert np.array_equal(load_ros_map(write_yaml(tmp_path / "r.yaml", "r.pgm", mode="raw")).cells, DEPOT.cells)
    write_p5(tmp_path / "c.pgm", depot_pixels("depot.pgm")[::2, ::2])
    coarse = load_ros_map(write_yaml(tmp_path / "c.yaml", "c.pgm", resolution=0.1))
    assert coarse.resolution == 0.1 and np.array_equal(coarse.cells, DEPOT.cells[::2, ::2])


def test_the_mode_is_read_whatever_its_case(tmp_path: Path) -> None:
    write_p5(tmp_path / "m.pgm", np.array([[26, 0, 255]]))
    fields = {"occupied_thresh": 1.0, "free_thresh": 0.0}
    assert _thresholds(tmp_path, "m.pgm", mode="Scale", **fields) == [[90, 100, 0]]
    with pytest.raises(FormatError) as err:
        _thresholds(tmp_path, "m.pgm", mode="Scaled", **fields)
    assert (err.value.location, err.value.got) == ("mode", "'Scaled'")
