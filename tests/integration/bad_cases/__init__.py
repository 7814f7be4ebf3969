"""The bad-input corpus: requests prefleet must refuse, each with the status it must answer.

Cases are data: ``HttpCase`` (method, path, body or files, who asks, expected status) and
``BusCase`` (key, raw payload, expected error code). Most JSON cases are made by mutating one
field of a valid request of every endpoint with values of the wrong type, out of range,
non-finite, too large, or with lone surrogates; the rest are hand-written GeoJSON, map files,
fleet documents and session requests. ``{H}``, ``{P0}``, ``{P1}`` in bodies stand for the map
hash and two points of interest of the test site (filled in by the test).

The cases are grouped by what they exercise: ``fields`` (one mutated field of every endpoint's
request, and GeoJSON), ``files`` (uploads), ``semantic`` (requests wrong for the stored state)
and ``bus`` (bus payloads); ``common`` holds the case types and the pieces they share.
"""

from tests.integration.bad_cases.bus import bus_cases
from tests.integration.bad_cases.common import GEO, TASK, BusCase, HttpCase
from tests.integration.bad_cases.fields import field_cases, geojson_cases
from tests.integration.bad_cases.files import file_cases
from tests.integration.bad_cases.semantic import semantic_cases

__all__ = [
    "GEO",
    "TASK",
    "BusCase",
    "HttpCase",
    "bus_cases",
    "field_cases",
    "file_cases",
    "geojson_cases",
    "semantic_cases",
]
