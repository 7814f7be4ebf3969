"""Variations of the depot's Nav2 files, written with numpy as other tools write them.

Each writer puts a map_server YAML and its image into a folder and returns the YAML's path;
the image is built from the depot's own pixels, so an import of a variation can be compared
with the depot's (same free/occupied cells, same keep-out zones, same speed limits).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.maps.pgm import read_pgm
from shared.sites.depot import DEPOT_DIR

Pixels = npt.NDArray[np.int64]


def depot_pixels(name: str) -> Pixels:
    """The 8-bit pixels of one of the depot's PGM images (top row first)."""
    return np.rint(read_pgm(DEPOT_DIR / name)).astype(np.int64)


def depot_graph() -> Any:
    return json.loads((DEPOT_DIR / "depot_graph.geojson").read_text(encoding="utf-8"))


def write_yaml(path: Path, image: str, **fields: Any) -> Path:
    """A map_server YAML with the depot's fields, ``fields`` replacing or adding to them."""
    doc: dict[str, Any] = {"image": image, "mode": "trinary", "resolution": 0.05, "origin": [0.0, 0.0, 0.0]}
    doc |= {"negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.25} | fields
    path.write_text("".join(f"{k}: {json.dumps(v)}\n" for k, v in doc.items()), encoding="utf-8")
    return path


def write_p5(path: Path, pixels: Pixels, maxval: int = 255) -> Path:
    """Binary PGM with a comment in its header (16-bit big-endian samples above maxval 255)."""
    dtype = ">u2" if maxval > 255 else "u1"
    header = f"P5\n# written by a test\n{pixels.shape[1]} {pixels.shape[0]}\n{maxval}\n".encode()
    path.write_bytes(header + pixels.astype(dtype).tobytes())
    return path


def write_p2(path: Path, pixels: Pixels, maxval: int = 255) -> Path:
    """Plain (ASCII) PGM with comment lines in its header and after each raster row."""
    lines = ["P2", "# plain PGM", f"{pixels.shape[1]} {pixels.shape[0]}", "# the maximum grey value", str(maxval)]
    lines += [" ".join(str(v) for v in row) + " # row" for row in pixels.tolist()]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path
