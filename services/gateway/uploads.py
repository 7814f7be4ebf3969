"""Uploaded map files: kept in a private folder for the request, read only from there.

Error messages name the uploaded file, never the server's folder. A ROS YAML file's
``image`` is the file uploaded with it under that path's last part: an absolute path or one into
a folder (``/home/me/maps/site.pgm``, ``maps/site.pgm``) names the uploaded ``site.pgm``.
A file is kept under its own (base) name, so a name the file system cannot hold (over
:data:`NAME_BYTES`, a NUL or another control character) is refused as the field's error.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from tempfile import TemporaryDirectory

from fastapi import UploadFile

from shared.errors import FormatError, InvalidInput, TooLarge
from shared.limits import DEFAULT_LIMITS, Limits
from shared.maps.grid import OccupancyGrid
from shared.maps.ros import load_ros_map, read_ros_meta
from shared.sites.files import load_map

CHUNK = 2**20
NAME_BYTES = 255  # the longest name of one file that Linux file systems hold, in bytes of UTF-8


class Uploads:
    """The files of one request by their (base) names."""

    def __init__(self, folder: Path, limits: Limits = DEFAULT_LIMITS) -> None:
        self.folder = folder
        self.limits = limits
        self.names: dict[str, Path] = {}

    def add(self, field: str, f: UploadFile) -> str:
        name = Path(f.filename or "").name
        if not name or name in (".", ".."):
            raise InvalidInput(field, "a file with a name")
        if len(name.encode("utf-8", "surrogatepass")) > NAME_BYTES or any(
            unicodedata.category(c) in ("Cc", "Cs") for c in name
        ):
            raise InvalidInput(field, f"a file name of at most {NAME_BYTES} bytes without control characters", name)
        if name in self.names:
            raise InvalidInput(field, "files with different names", name)
        path = self.folder / name
        size = 0
        with path.open("wb") as out:
            while chunk := f.file.read(CHUNK):
                size += len(chunk)
                if size > self.limits.file_bytes:
                    raise TooLarge(field, f"a file of at most {self.limits.file_bytes:,} bytes", name)
                out.write(chunk)
        self.names[name] = path
        return name

    def _hide(self, exc: FormatError) -> FormatError:
        """The same error with the uploaded file's name instead of the server path."""
        shown = Path(exc.path or "").name
        return FormatError(shown, exc.location or "file", exc.expected or "a readable file", exc.got)

    def grid(self, name: str, *, resolution: float = 1.0) -> OccupancyGrid:
        """The map of an uploaded ``.yaml`` (with its uploaded image) or ``.map`` file."""
        path = self.names[name]
        try:
            if path.suffix.lower() in (".yaml", ".yml"):
                image = read_ros_meta(path, limits=self.limits).image
                if image.name not in self.names or self.names[image.name].suffix.lower() in (".yaml", ".yml"):
                    uploaded = ", ".join(n for n in self.names if n != name) or "none"
                    raise FormatError(
                        name, "image", f"the name of an image file uploaded with it (uploaded: {uploaded})", image.name
                    )
                grid = load_ros_map(path, limits=self.limits, image=self.names[image.name])
            else:
                grid = load_map(path, resolution=resolution, limits=self.limits)
        except FormatError as exc:
            raise self._hide(exc) from None
        except TooLarge as exc:
            where, _, part = (exc.field or "").partition(":")
            raise TooLarge(f"{Path(where).name}:{part}", exc.expected or "", exc.got) from None
        return OccupancyGrid(grid.cells, grid.resolution, grid.origin, grid.points_of_interest, name=Path(name).stem)

    def text(self, name: str) -> str:
        try:
            return self.names[name].read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise FormatError(name, "file", "a UTF-8 text file", str(exc)) from None


@contextmanager
def uploads(limits: Limits = DEFAULT_LIMITS) -> Iterator[Uploads]:
    with TemporaryDirectory(prefix="prefleet-upload-") as tmp:
        yield Uploads(Path(tmp), limits)
