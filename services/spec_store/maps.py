"""Maps in SQLite, stored once under their content hash (mixed into the SQLite repository).

A map's identity is its cells, resolution and origin (:meth:`OccupancyGrid.content_hash`). The
same map uploaded again is the stored one: it keeps the name and the lattice it was first stored
with, and the answer says so (:class:`StoredMap`). An upload that names another lattice for it is
refused (:func:`other_lattice`) rather than changing, without a word, the lattice every later
specification on the map is created with; a specification names its own lattice for that.
"""

from __future__ import annotations

import json
import sqlite3
from contextlib import AbstractContextManager
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Protocol

import numpy as np

from shared.errors import Conflict, NotFound, excerpt
from shared.maps.grid import OccupancyGrid, PointOfInterest

# The lattice every map and spec version written before lattices were stored was planned on;
# pinned here, so that a change of the defaults in shared/lattice/config.py changes none of them.
LEGACY_LATTICE = json.dumps(
    {
        "kind": "lattice",
        "step_m": 0.5,
        "headings": 8,
        "speeds_mps": [0.0, 0.5, 1.0, 1.5],
        "max_turn_speed_mps": 1.0,
        "rotate_rad_s": 1.0,
        "footprint_radius_m": 0.3,
        "feature_samples": 4,
        "connectivity": None,
        "features": "count",
    },
    separators=(",", ":"),
)


@dataclass(frozen=True)
class StoredMap:
    """A map as stored: its hash, whether this upload stored it, and the name, points of interest
    and lattice it has now."""

    map_hash: str
    created: bool
    name: str
    pois: tuple[PointOfInterest, ...]
    lattice: dict[str, Any]


def other_lattice(name: str, map_hash: str, stored: dict[str, Any], given: dict[str, Any]) -> Conflict:
    """The refusal of an upload of the stored map ``name`` with a lattice other than its own,
    naming every setting that differs (stored and given value) and what to do instead."""
    keys = sorted(set(stored) | set(given))
    differs = [f"{k} {excerpt(stored.get(k))} stored, {excerpt(given.get(k))} given" for k in keys]
    differs = [d for d, k in zip(differs, keys, strict=True) if stored.get(k) != given.get(k)]
    return Conflict(
        f"map {name} ({map_hash[:12]}) is stored already with another lattice ({'; '.join(differs)}):"
        " an upload does not change a stored map's lattice; leave the lattice out to use the stored one,"
        " or give the lattice to the specification",
        "lattice",
    )


def _pois(doc: str) -> tuple[PointOfInterest, ...]:
    return tuple(PointOfInterest(n, x, y, k) for n, x, y, k in json.loads(doc))


class _Db(Protocol):
    _db: sqlite3.Connection

    def _tx(self) -> AbstractContextManager[sqlite3.Connection]: ...


class MapStorage:
    """Maps by content hash (mixed into the SQLite repository: uses its ``_db`` and ``_tx``)."""

    def put_map(self: _Db, grid: OccupancyGrid, lattice: dict[str, Any] | None = None) -> StoredMap:
        """Store a map under its content hash; ``lattice`` is the site's lattice for specs created on it.

        A map stored already keeps its name and its lattice: a ``lattice`` other than the stored
        one raises :func:`other_lattice` and writes nothing (``None``: the stored one; for a new
        map, the lattice data written before lattices were stored was planned on). Points of
        interest are not part of the content: a stored map takes the given ones, if any.
        """
        h = grid.content_hash()
        pois = json.dumps([[p.name, p.x, p.y, p.kind] for p in grid.points_of_interest])
        with self._tx() as db:
            row = db.execute("SELECT name, lattice, pois FROM maps WHERE hash = ?", (h,)).fetchone()
            if row is not None:
                name, stored = row[0], json.loads(row[1])
                if lattice is not None and lattice != stored:
                    raise other_lattice(name, h, stored, lattice)
                if grid.points_of_interest:
                    db.execute("UPDATE maps SET pois = ? WHERE hash = ?", (pois, h))
                return StoredMap(h, False, name, grid.points_of_interest or _pois(row[2]), stored)
            doc = json.dumps(lattice) if lattice is not None else LEGACY_LATTICE
            db.execute(
                "INSERT INTO maps VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    h,
                    grid.name,
                    grid.rows,
                    grid.cols,
                    grid.resolution,
                    grid.origin[0],
                    grid.origin[1],
                    np.ascontiguousarray(grid.cells).tobytes(),
                    pois,
                    datetime.now(UTC).isoformat(timespec="milliseconds"),
                    doc,
                ),
            )
        return StoredMap(h, True, grid.name, grid.points_of_interest, json.loads(doc))

    def set_pois(self: _Db, map_hash: str, pois: list[PointOfInterest]) -> list[PointOfInterest]:
        """Replace a stored map's points of interest (not part of its content hash); all of
        them, so an empty list removes every one."""
        doc = json.dumps([[p.name, p.x, p.y, p.kind] for p in pois])
        with self._tx() as db:
            if db.execute("UPDATE maps SET pois = ? WHERE hash = ?", (doc, map_hash)).rowcount == 0:
                raise NotFound("map", map_hash)
        return list(pois)

    def map_lattice(self: _Db, map_hash: str) -> dict[str, Any]:
        row = self._db.execute("SELECT lattice FROM maps WHERE hash = ?", (map_hash,)).fetchone()
        if row is None:
            raise NotFound("map", map_hash)
        result: dict[str, Any] = json.loads(row[0])
        return result

    def get_map(self: _Db, map_hash: str) -> OccupancyGrid:
        row = self._db.execute(
            "SELECT name, rows, cols, resolution, origin_x, origin_y, cells, pois FROM maps WHERE hash = ?", (map_hash,)
        ).fetchone()
        if row is None:
            raise NotFound("map", map_hash)
        name, rows, cols, res, ox, oy, cells, pois = row
        grid_cells = np.frombuffer(cells, dtype=np.int8).reshape(rows, cols).copy()
        return OccupancyGrid(grid_cells, res, (ox, oy), _pois(pois), name)
