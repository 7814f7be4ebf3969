"""Netpbm greyscale images (PGM ``P5`` binary and ``P2`` plain), read and written exactly.

Pillow reads PGM too, but its errors do not say which header field or sample is wrong;
map files come from many tools, so this reader reports the line and field it choked on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from shared.errors import FormatError


def _tokens(data: bytes, start: int, count: int, path: str) -> tuple[list[tuple[int, int]], int]:
    """Read ``count`` whitespace-separated integer tokens (skipping ``#`` comments) from ``start``.

    Returns the tokens with their 1-based line numbers and the offset just after the last one.
    """
    out: list[tuple[int, int]] = []
    i = start
    n = len(data)
    while len(out) < count:
        while i < n and data[i : i + 1].isspace():
            i += 1
        if i < n and data[i : i + 1] == b"#":
            while i < n and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        if i >= n:
            line = data.count(b"\n", 0, i) + 1
            raise FormatError(path, f"line {line}", f"{count} header/sample integers", f"only {len(out)}")
        j = i
        while j < n and not data[j : j + 1].isspace() and data[j : j + 1] != b"#":
            j += 1
        word = data[i:j]
        line = data.count(b"\n", 0, i) + 1
        if not word.isdigit():
            raise FormatError(path, f"line {line}", "a non-negative integer", word.decode("latin-1"))
        out.append((int(word), line))
        i = j
    return out, i


def read_pgm(path: Path) -> npt.NDArray[np.float64]:
    """Read a PGM file into an array of grey levels scaled to [0, 255] (top image row first)."""
    p = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FormatError(p, "file", "a readable PGM image", str(exc)) from exc
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise FormatError(p, "line 1", "PGM magic number 'P5' or 'P2'", magic.decode("latin-1"))
    header, offset = _tokens(data, 2, 3, p)
    (width, _), (height, _), (maxval, maxval_line) = header
    if width <= 0 or height <= 0:
        raise FormatError(p, "header width/height", "positive image dimensions", (width, height))
    if not 0 < maxval < 65536:
        raise FormatError(p, f"line {maxval_line}", "maxval in 1..65535", maxval)
    count = width * height
    if magic == b"P5":
        offset += 1  # exactly one whitespace byte separates the header from the raster
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
        need = count * dtype.itemsize
        raster = data[offset : offset + need]
        if len(raster) < need:
            raise FormatError(p, "raster", f"{need} bytes of samples for {width}x{height}", f"{len(raster)} bytes")
        values = np.frombuffer(raster, dtype=dtype).astype(np.float64)
    else:
        samples, _ = _tokens(data, offset, count, p)
        values = np.array([v for v, _ in samples], dtype=np.float64)
    if bool((values > maxval).any()):
        raise FormatError(p, "raster", f"samples <= maxval {maxval}", float(values.max()))
    return (values * (255.0 / maxval)).reshape(height, width)


def write_pgm(path: Path, image: npt.NDArray[np.uint8]) -> None:
    """Write an 8-bit greyscale image as binary PGM (``P5``), top image row first."""
    if image.ndim != 2 or image.dtype != np.uint8:
        raise FormatError(str(path), "image", "a 2-D uint8 array")
    header = f"P5\n{image.shape[1]} {image.shape[0]}\n255\n".encode("ascii")
    path.write_bytes(header + np.ascontiguousarray(image).tobytes())
