"""What every part of the bad-input corpus is made of: the case types and the shared pieces.

``HttpCase`` and ``BusCase`` are the cases; ``square``, ``feature`` and ``collection`` build
GeoJSON; ``GEO`` and ``TASK`` are a valid rule set and task; ``BIG`` and ``SURROGATE`` are the
over-long and lone-surrogate strings; ``dump`` writes a body as JSON, non-finite numbers included.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

BIG = "x" * 20_000  # over the string limit (10,000): 413
SURROGATE = "\ud800"  # json.dumps writes it as the escape \ud800


@dataclass(frozen=True)
class HttpCase:
    id: str
    method: str
    path: str
    status: int
    json: Any = None
    content: bytes | None = None
    files: list[tuple[str, tuple[str, bytes]]] | None = None
    data: dict[str, str] | None = None
    role: str = "fleet-manager"
    headers: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class BusCase:
    id: str
    service: str
    op: str
    payload: bytes
    code: str = "invalid_input"


def square(x: float = 2.0, y: float = 2.0, s: float = 2.0) -> list[list[list[float]]]:
    return [[[x, y], [x + s, y], [x + s, y + s], [x, y + s], [x, y]]]


def feature(kind: str = "avoid_zone", coords: Any = None, **props: Any) -> dict[str, Any]:
    geometry = {"type": "Polygon", "coordinates": square() if coords is None else coords}
    return {"type": "Feature", "properties": {"kind": kind, **props}, "geometry": geometry}


def collection(*features: Any, **extra: Any) -> dict[str, Any]:
    return {"type": "FeatureCollection", "features": list(features), **extra}


GEO = collection(feature())
TASK = {"from": "{P0}", "to": "{P1}"}


def dump(body: Any) -> bytes:
    return json.dumps(body, allow_nan=True).encode()  # inf as Infinity: the guard refuses it
