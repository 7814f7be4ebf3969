"""Import and export of ROS ``map_server`` maps (a YAML file naming a PGM or PNG image).

A pixel's shade ``s`` in [0, 1] is the mean of its colour channels (in mode ``trinary`` the
alpha channel too, when the image has one) over the image's maximum value (255, or 65535 for
16-bit images); occupancy ``p = 1 - s`` (or ``s`` with ``negate: 1``). Mode ``trinary``:
``p > occupied_thresh`` -> 100, ``p < free_thresh`` -> 0, else unknown (-1). Mode ``scale``:
as trinary but values in between become ``rint(100 (p - free) / (occ - free))``, and a pixel
that is not fully opaque is unknown. Mode ``raw``: ``rint(255 s)`` itself, values above 100
unknown (``negate`` does not apply). These are Nav2 map_server's rules; the image's top row is
the map's largest y. An ``image`` path is relative to the YAML file unless it is absolute.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from PIL import Image, UnidentifiedImageError

from shared.errors import FormatError
from shared.limits import DEFAULT_LIMITS, Limits, at_most
from shared.maps.grid import OCCUPIED, UNKNOWN, OccupancyGrid
from shared.maps.pgm import read_pgm, write_pgm

MODES = ("trinary", "scale", "raw")
_PIL_MODES = ("1", "L", "LA", "P", "PA", "RGB", "RGBA", "CMYK", "YCbCr")  # read through RGBA


class _PlainLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` without anchors and aliases: a map file needs none, and an alias
    can expand a few hundred bytes into gigabytes (a "billion laughs" document)."""

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        event = self.peek_event()  # type: ignore[no-untyped-call]
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            raise yaml.composer.ComposerError(
                None, None, "anchors and aliases are not allowed in a map file", event.start_mark
            )
        return super().compose_node(parent, index)


@dataclass(frozen=True)
class RosMapMeta:
    """The fields of a map_server YAML file."""

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str


_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _float(value: Any) -> float | None:
    """A finite number, or ``None``. A string written as a number counts: YAML 1.1 reads ``1e-05``
    (no dot, as C++ map savers write small values) or a quoted ``"0.05"`` as strings, where
    map_server's YAML reader takes them as numbers."""
    if isinstance(value, str) and _NUMBER.fullmatch(value.strip()):
        value = float(value)
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        return None
    return float(value)


def _number(path: str, doc: dict[str, Any], key: str, default: float | None = None) -> float:
    if key not in doc:
        if default is None:
            raise FormatError(path, key, "a number (required field)")
        return default
    value = _float(doc[key])
    if value is None:
        raise FormatError(path, key, "a finite number", doc[key])
    return value


def read_ros_meta(yaml_path: Path, *, limits: Limits = DEFAULT_LIMITS) -> RosMapMeta:
    """Parse and validate a map_server YAML file; image paths are relative to it.

    The file is at most ``limits.yaml_bytes`` long and has no anchors or aliases.
    """
    p = str(yaml_path)
    try:
        with yaml_path.open("rb") as f:
            raw = f.read(limits.yaml_bytes + 1)
        at_most(f"{p}:file", "bytes of YAML", len(raw), limits.yaml_bytes)
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(p, "file", "a readable UTF-8 YAML file", str(exc)) from exc
    try:
        doc = yaml.load(text, Loader=_PlainLoader)  # a safe loader without aliases
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "document"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise FormatError(p, where, "valid YAML", str(problem)[:80]) from exc
    if not isinstance(doc, dict):
        raise FormatError(p, "document", "a YAML mapping with image, resolution and origin")
    image = doc.get("image")
    if not isinstance(image, str) or not image:
        raise FormatError(p, "image", "a non-empty image file name", image)
    resolution = _number(p, doc, "resolution")
    if resolution <= 0:
        raise FormatError(p, "resolution", "a positive number of metres per pixel", resolution)
    given = doc.get("origin")
    origin = [_float(v) for v in given] if isinstance(given, list) else []
    if len(origin) != 3 or any(v is None for v in origin):
        raise FormatError(p, "origin", "a list [x, y, yaw] of three finite numbers", given)
    x, y, yaw = (float(v or 0.0) for v in origin)
    if abs(yaw) > 1e-9:
        raise FormatError(p, "origin[2]", "yaw 0 (rotated maps are not supported)", yaw)
    negate = doc.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise FormatError(p, "negate", "0 or 1", negate)
    occ = _number(p, doc, "occupied_thresh", 0.65)
    free = _number(p, doc, "free_thresh", 0.196)
    if not 0.0 <= free <= occ <= 1.0:
        raise FormatError(p, "free_thresh/occupied_thresh", "0 <= free_thresh <= occupied_thresh <= 1", (free, occ))
    given_mode = doc.get("mode", "trinary")
    mode = given_mode.lower() if isinstance(given_mode, str) else given_mode  # map_server ignores case
    if mode not in MODES:
        raise FormatError(p, "mode", "one of trinary, scale, raw", given_mode)
    return RosMapMeta(
        image=(yaml_path.parent / image),
        resolution=resolution,
        origin=(x, y, yaw),
        negate=bool(negate),
        occupied_thresh=occ,
        free_thresh=free,
        mode=str(mode),
    )


def _read_pixels(
    image_path: Path, limits: Limits = DEFAULT_LIMITS
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    """Grey levels in [0, 255] (the mean of the colour channels) and the alpha channel in
    [0, 255] (``None`` for an image without one), top row first.

    A 16-bit image (PGM maxval above 255, 16-bit greyscale PNG) is scaled from its own range.
    An image of more than ``limits.map_cells`` pixels is refused from its header, before its
    pixels are decompressed (a small PNG can hold a huge image).
    """
    if image_path.suffix.lower() == ".pgm":
        return read_pgm(image_path, limits=limits), None
    try:
        with Image.open(image_path) as img:
            at_most(f"{image_path}:header", "pixels", img.width * img.height, limits.map_cells)
            img.load()
            if img.mode == "I" or img.mode.startswith("I;16"):  # 16-bit greyscale: 0..65535
                wide = np.asarray(img).astype(np.float64)
                if wide.size and (wide.min() < 0 or wide.max() > 65535):
                    raise FormatError(str(image_path), "pixels", "grey levels in 0..65535", float(wide.max()))
                return wide * (255.0 / 65535.0), None
            if img.mode not in _PIL_MODES:
                raise FormatError(str(image_path), "pixels", "an 8-bit or 16-bit grey, RGB or palette image", img.mode)
            has_alpha = img.mode in ("LA", "RGBA", "PA") or "transparency" in img.info
            rgba = np.asarray(img.convert("RGBA"))
    except FileNotFoundError as exc:
        raise FormatError(str(image_path), "file", "an existing image file") from exc
    except (UnidentifiedImageError, OSError, Image.DecompressionBombError) as exc:
        said = str(exc).replace(str(image_path), image_path.name)  # the reader's words, without the folder
        raise FormatError(str(image_path), "file", "a PGM or PNG image", said[:80]) from exc
    grey = rgba[..., :3].sum(axis=2, dtype=np.uint16) / 3.0
    return grey, (rgba[..., 3].astype(np.float64) if has_alpha else None)


def occupancy_from_pixels(
    grey: npt.NDArray[np.float64], alpha: npt.NDArray[np.float64] | None, meta: RosMapMeta
) -> npt.NDArray[np.int8]:
    """Apply the map_server thresholds to grey levels (top row first) -> cells (bottom row first).

    Parameters
    ----------
    grey
        The mean of each pixel's colour channels, in [0, 255].
    alpha
        Each pixel's opacity in [0, 255] (255 opaque), or ``None`` for an image without alpha.
    meta
        The map's YAML fields (mode, negate, thresholds).

    Returns
    -------
    numpy.ndarray
        int8 cells, 0..100 or -1 unknown, the map's bottom row first.
    """
    if meta.mode == "raw":
        level = np.rint(grey)
        cells = np.where(level <= 100, level, UNKNOWN)
    else:
        shade = grey if alpha is None or meta.mode != "trinary" else (3.0 * grey + alpha) / 4.0
        p = shade / 255.0 if meta.negate else (255.0 - shade) / 255.0
        cells = np.full(grey.shape, UNKNOWN, dtype=np.float64)
        cells[p > meta.occupied_thresh] = OCCUPIED
        cells[p < meta.free_thresh] = 0
        if meta.mode == "scale":
            between = (p >= meta.free_thresh) & (p <= meta.occupied_thresh)
            span = max(meta.occupied_thresh - meta.free_thresh, 1e-12)
            cells[between] = np.rint(100.0 * (p[between] - meta.free_thresh) / span)
            if alpha is not None:
                cells[alpha < 255] = UNKNOWN
    return np.ascontiguousarray(cells[::-1]).astype(np.int8)


def load_ros_map(
    yaml_path: Path | str, *, name: str | None = None, limits: Limits = DEFAULT_LIMITS, image: Path | None = None
) -> OccupancyGrid:
    """Load a map_server map (YAML + PGM/PNG) as an :class:`OccupancyGrid`.

    ``image``, when given, is read instead of the file the YAML names (an upload's copy of it).
    """
    path = Path(yaml_path)
    meta = read_ros_meta(path, limits=limits)
    image = image or meta.image
    if not image.exists():
        raise FormatError(str(path), "image", "an image file that exists", str(meta.image))
    grey, alpha = _read_pixels(image, limits)
    cells = occupancy_from_pixels(grey, alpha, meta)
    return OccupancyGrid(cells, meta.resolution, (meta.origin[0], meta.origin[1]), name=name or path.stem)


def save_ros_map(grid: OccupancyGrid, yaml_path: Path | str) -> Path:
    """Write ``grid`` as a trinary map_server map (YAML + binary PGM beside it).

    Free cells are written 254, occupied 0, unknown 205 (the values map_saver uses), so that
    ``load_ros_map(save_ros_map(g))`` returns ``g``'s free/occupied/unknown classes exactly.
    """
    path = Path(yaml_path)
    image_path = path.with_suffix(".pgm")
    cells = grid.cells[::-1]
    img = np.full(cells.shape, 205, dtype=np.uint8)
    img[(cells >= 0) & (cells < 50)] = 254
    img[cells >= 50] = 0
    write_pgm(image_path, img)
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(grid.resolution),
        "origin": [float(grid.origin[0]), float(grid.origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    path.write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    return path
