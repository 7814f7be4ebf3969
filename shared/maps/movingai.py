"""Import and export of the MovingAI benchmark grid format (``.map``).

::

    type octile
    height 2
    width 3
    map
    .@.
    ..T

``.``, ``G`` and ``S`` are passable; ``@``, ``O``, ``T`` and ``W`` are not. The first map
line is the top of the map (largest y). MovingAI grids carry no scale, so the resolution in
metres per cell is a parameter.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared.errors import FormatError
from shared.limits import DEFAULT_LIMITS, Limits, at_most
from shared.maps.grid import OCCUPIED, OccupancyGrid

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")
_CELL = np.full(128, -1, dtype=np.int16)  # ASCII code -> cell value; -1: not a map character
_CELL[[ord(c) for c in PASSABLE]] = 0
_CELL[[ord(c) for c in BLOCKED]] = OCCUPIED


def parse_movingai(
    text: str, *, path: str = "<text>", resolution: float = 1.0, limits: Limits = DEFAULT_LIMITS
) -> OccupancyGrid:
    """Parse MovingAI text; errors name the line and what was expected.

    Linear in the text's length; more than ``limits.map_cells`` cells are refused from the header.
    """
    lines = text.splitlines()
    header: dict[str, str] = {}
    expected = ("type", "height", "width", "map")
    for i, key in enumerate(expected):
        if i >= len(lines):
            raise FormatError(path, f"line {i + 1}", f"header line '{key}'", "end of file")
        parts = lines[i].split()
        if not parts or parts[0] != key or (key == "map") != (len(parts) == 1) or len(parts) > 2:
            want = "'map'" if key == "map" else f"'{key} <value>'"
            raise FormatError(path, f"line {i + 1}", want, lines[i])
        header[key] = parts[1] if len(parts) == 2 else ""
    if header["type"] != "octile":
        raise FormatError(path, "line 1", "type octile", header["type"])
    try:
        height, width = int(header["height"]), int(header["width"])
    except ValueError as exc:
        raise FormatError(path, "line 2-3", "integer height and width", (header["height"], header["width"])) from exc
    if height <= 0 or width <= 0:
        raise FormatError(path, "line 2-3", "positive height and width", (height, width))
    at_most(f"{path}:line 2-3", "cells", height * width, limits.map_cells)
    body = lines[4:]
    while body and not body[-1].strip():
        body.pop()
    if len(body) != height:
        raise FormatError(path, f"line {5 + min(len(body), height)}", f"{height} map rows", f"{len(body)} rows")
    for r, row in enumerate(body):
        if len(row) != width:
            raise FormatError(path, f"line {5 + r}", f"{width} characters", f"{len(row)} characters")
    codes = np.frombuffer("".join(body).encode("utf-32-le"), dtype="<u4").reshape(height, width)
    values = np.where(codes < 128, _CELL[np.minimum(codes, 127)], -1)
    if bool((values < 0).any()):
        r, c = (int(v[0]) for v in np.nonzero(values < 0))
        raise FormatError(path, f"line {5 + r} column {c + 1}", "one of . G S @ O T W", body[r][c])
    cells = values.astype(np.int8)
    return OccupancyGrid(np.ascontiguousarray(cells[::-1]), resolution, name=Path(path).stem)


def load_movingai(path: Path | str, *, resolution: float = 1.0, limits: Limits = DEFAULT_LIMITS) -> OccupancyGrid:
    """Load a MovingAI ``.map`` file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(str(p), "file", "a readable ASCII MovingAI map", str(exc)[:80]) from exc
    return parse_movingai(text, path=str(p), resolution=resolution, limits=limits)


def format_movingai(grid: OccupancyGrid) -> str:
    """Render a grid as MovingAI text: free cells ``.``, everything else ``@``."""
    rows = ["".join("." if 0 <= v < 50 else "@" for v in row) for row in grid.cells[::-1]]
    return "\n".join(["type octile", f"height {grid.rows}", f"width {grid.cols}", "map", *rows]) + "\n"
