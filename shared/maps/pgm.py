"""Netpbm greyscale images (PGM ``P5`` binary and ``P2`` plain), read and written exactly.

Pillow reads PGM too, but its errors do not say which header field or sample is wrong;
map files come from many tools, so this reader reports the line and field it choked on.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import numpy as np
import numpy.typing as npt

from shared.errors import FormatError
from shared.limits import DEFAULT_LIMITS, Limits, at_most

_WORD = re.compile(rb"#[^\r\n]*|[^\s#]+")  # a comment to the end of its line, or one token
_COMMENT = re.compile(rb"#[^\r\n]*")
_TOKEN = re.compile(rb"\S+")


def _line(data: bytes, offset: int) -> int:
    return data.count(b"\n", 0, offset) + 1


def _header(data: bytes, path: str) -> tuple[list[tuple[int, int]], int]:
    """The three header integers (width, height, maxval) with their byte offsets, and the offset
    just after the last one. One pass from the start, comments skipped."""
    out: list[tuple[int, int]] = []
    pos = 2
    for m in _WORD.finditer(data, 2):
        if m.group().startswith(b"#"):
            continue
        word = m.group()
        if not word.isdigit():
            raise FormatError(path, f"line {_line(data, m.start())}", "a non-negative integer", word.decode("latin-1"))
        out.append((int(word), m.start()))
        pos = m.end()
        if len(out) == 3:
            return out, pos
    raise FormatError(path, f"line {_line(data, len(data))}", "3 header/sample integers", f"only {len(out)}")


def _plain_samples(data: bytes, offset: int, count: int, path: str) -> npt.NDArray[np.float64]:
    """``count`` whitespace-separated decimal samples of a plain (P2) raster, in linear time."""
    body = data[offset:]
    if b"#" in body:  # blank comments out, keeping every byte's offset
        body = _COMMENT.sub(lambda m: b" " * len(m.group()), body)
    words = body.split(maxsplit=count)[:count]
    if len(words) < count:
        raise FormatError(
            path, f"line {_line(data, len(data))}", f"{count} header/sample integers", f"only {len(words)}"
        )
    arr = np.array(words, dtype=np.bytes_)
    bad = ~np.char.isdigit(arr)
    if bool(bad.any()):
        k = int(np.argmax(bad))
        m = next(itertools.islice(_TOKEN.finditer(body), k, None))
        raise FormatError(
            path, f"line {_line(data, offset + m.start())}", "a non-negative integer", words[k][:20].decode("latin-1")
        )
    if bool((np.char.str_len(arr) > 18).any()):  # beyond any maxval, and beyond int64
        raise FormatError(path, "raster", "samples <= maxval 65535", "a longer number")
    return arr.astype(np.int64).astype(np.float64)


def read_pgm(path: Path, *, limits: Limits = DEFAULT_LIMITS) -> npt.NDArray[np.float64]:
    """Read a PGM file into an array of grey levels scaled to [0, 255] (top image row first).

    Linear in the file's size; an image of more than ``limits.map_cells`` pixels is refused
    from its header, before its raster is read.
    """
    p = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FormatError(p, "file", "a readable PGM image", str(exc)) from exc
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise FormatError(p, "line 1", "PGM magic number 'P5' or 'P2'", magic.decode("latin-1"))
    header, offset = _header(data, p)
    (width, _), (height, _), (maxval, maxval_at) = header
    if width <= 0 or height <= 0:
        raise FormatError(p, "header width/height", "positive image dimensions", (width, height))
    at_most(f"{p}:header", "pixels", width * height, limits.map_cells)
    if not 0 < maxval < 65536:
        raise FormatError(p, f"line {_line(data, maxval_at)}", "maxval in 1..65535", maxval)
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
        values = _plain_samples(data, offset, count, p)
    if bool((values > maxval).any()):
        raise FormatError(p, "raster", f"samples <= maxval {maxval}", float(values.max()))
    return (values * (255.0 / maxval)).reshape(height, width)


def write_pgm(path: Path, image: npt.NDArray[np.uint8]) -> None:
    """Write an 8-bit greyscale image as binary PGM (``P5``), top image row first."""
    if image.ndim != 2 or image.dtype != np.uint8:
        raise FormatError(str(path), "image", "a 2-D uint8 array")
    header = f"P5\n{image.shape[1]} {image.shape[0]}\n255\n".encode("ascii")
    path.write_bytes(header + np.ascontiguousarray(image).tobytes())
