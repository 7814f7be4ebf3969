"""How much prefleet accepts: one settings object with safe defaults, validated once.

Every service builds its :class:`Limits` at start (:func:`limits_from`: the defaults, then
the environment ``PREFLEET_LIMIT_<NAME>=<int>``, then ``--limit NAME=VALUE`` flags) and
passes it down; core functions take it as a keyword with these defaults. A value over a
size limit is refused with :class:`~shared.errors.TooLarge` (HTTP 413), a value out of a
range or too deep with :class:`~shared.errors.InvalidInput` (422), before anything is
stored.

=================  ==============  ===========================================================
limit              default         what
=================  ==============  ===========================================================
body_bytes         32 MiB          one HTTP request body (uploads; counted while it streams)
json_bytes         4 MiB           one JSON request body
json_depth         32              nesting of arrays and objects in a JSON body
string_chars       10,000          one string (or object key) of a JSON body
file_bytes         32 MiB          one uploaded file
yaml_bytes         64 KiB          one map_server YAML file (no anchors or aliases)
map_cells          25,000,000      cells of a map, pixels of its image (a 5000 x 5000 grid)
rules              2,000           features of one specification
vertices           10,000          positions of one polygon (all its rings)
spec_vertices      200,000         positions of all polygons of one specification
geojson_depth      12              nesting of a specification's GeoJSON document
tasks              200             tasks of one session or plan request
assignments        2,000           robot assignments of the fleet document
robots_per_task    64              robots named for one task of a session
style_jobs         1               style learning jobs running at once (each holds a planner worker)
drive_rows         1,500,000       rows of all recorded drives of one style request: they go to a
                                   planner worker in one bus request (40 bytes a row; 64 MiB at most)
=================  ==============  ===========================================================

Numbers in JSON bodies are finite and integers within +-2**53 (what every JSON parser reads
exactly); strings hold no lone surrogates (they cannot be stored as UTF-8).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from shared.errors import InvalidInput, TooLarge

MAX_SAFE_INT = 2**53
ENV_PREFIX = "PREFLEET_LIMIT_"


@dataclass(frozen=True)
class Limits:
    body_bytes: int = 32 * 2**20
    json_bytes: int = 4 * 2**20
    json_depth: int = 32
    string_chars: int = 10_000
    file_bytes: int = 32 * 2**20
    yaml_bytes: int = 64 * 2**10
    map_cells: int = 25_000_000
    rules: int = 2_000
    vertices: int = 10_000
    spec_vertices: int = 200_000
    geojson_depth: int = 12
    tasks: int = 200
    assignments: int = 2_000
    robots_per_task: int = 64
    style_jobs: int = 1
    drive_rows: int = 1_500_000

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidInput(f"limit {f.name}", "a positive integer", value)


DEFAULT_LIMITS = Limits()
NAMES = tuple(f.name for f in fields(Limits))


def limits_from(environ: Mapping[str, str], overrides: Iterable[str] = ()) -> Limits:
    """Defaults, then ``PREFLEET_LIMIT_<NAME>`` variables, then ``NAME=VALUE`` overrides."""
    values: dict[str, int] = {}
    pairs = [(k.removeprefix(ENV_PREFIX).lower(), v) for k, v in environ.items() if k.startswith(ENV_PREFIX)]
    for text in overrides:
        name, sep, value = text.partition("=")
        if not sep:
            raise InvalidInput("--limit", "NAME=VALUE, NAME one of " + ", ".join(NAMES), text)
        pairs.append((name.strip().lower(), value))
    for name, value in pairs:
        if name not in NAMES:
            raise InvalidInput("limit", "one of " + ", ".join(NAMES), name)
        try:
            values[name] = int(value.replace("_", ""))
        except ValueError:
            raise InvalidInput(f"limit {name}", "an integer", value) from None
    return replace(DEFAULT_LIMITS, **values)


def at_most(field: str, what: str, count: int, limit: int) -> None:
    """Refuse ``count`` above ``limit`` (:class:`TooLarge`, naming the field and the limit)."""
    if count > limit:
        raise TooLarge(field, f"at most {limit:,} {what}", count)


def check_document(doc: Any, *, max_depth: int, max_chars: int, field: str = "body") -> None:
    """Refuse a decoded JSON document that nests deeper than ``max_depth`` arrays/objects, has a
    string or key longer than ``max_chars`` or with a lone surrogate, an integer beyond
    +-2**53 or a non-finite number. Iterative: the document's depth never meets Python's
    recursion limit. The fault is named by its path under ``field`` (``geojson.features[0]``);
    under ``"body"``, a request body's, by its path alone (``tasks[0].from``)."""
    stack: list[tuple[Any, str, int]] = [(doc, field, 0)]
    while stack:
        value, where, depth = stack.pop()
        if isinstance(value, dict | list):
            if depth + 1 > max_depth:
                raise InvalidInput(where, f"a document nested at most {max_depth} deep")
            items = value.items() if isinstance(value, dict) else enumerate(value)
            # a request body's fields are named as its schema names them: `tasks[0]`, not `body.tasks[0]`
            base = "" if depth == 0 and where == "body" else where
            for key, item in items:
                if isinstance(key, str):
                    _check_string(f"{where} key", key, max_chars)
                    named = len(key) <= 40 and key.isidentifier()
                    sub = (f"{base}.{key}" if base else key) if named else f"{base}[…]"
                else:
                    sub = f"{base}[{key}]"
                stack.append((item, sub, depth + 1))
        elif isinstance(value, str):
            _check_string(where, value, max_chars)
        elif isinstance(value, bool) or value is None:
            continue
        elif isinstance(value, int):
            if abs(value) > MAX_SAFE_INT:
                raise InvalidInput(where, "an integer within +-2**53", "a larger integer")
        elif isinstance(value, float) and not math.isfinite(value):
            raise InvalidInput(where, "a finite number", value)


def _check_string(where: str, value: str, max_chars: int) -> None:
    if len(value) > max_chars:
        raise TooLarge(where, f"a string of at most {max_chars:,} characters", len(value))
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise InvalidInput(where, "text without lone surrogates (valid Unicode)") from None
