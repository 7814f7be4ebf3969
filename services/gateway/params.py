"""Path and query parameters of the HTTP API, typed by the contracts' own types (one source).

Typed here, a parameter is checked at the edge and documented in ``/openapi.json`` with the
constraints the contracts enforce (an id's pattern, a version's range, a map hash's 64 hex digits).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, TypeVar
from urllib.parse import urlencode

from fastapi import Path, Query, Response
from starlette.convertors import StringConvertor, register_url_convertor

from shared.contracts.common import PAGE_MAX, Id, MapHash, Version
from shared.contracts.learner import ProposalId


class MapHashConvertor(StringConvertor):
    """``{map_hash:map_hash}``: any path segment but ``generate``, so that ``/maps/generate`` is its
    own resource (``GET`` there is a 405), not a map hash that is too short; any other malformed
    hash is still a 422 naming ``map_hash``."""

    regex = "(?!generate(?:/|$))[^/]+"


register_url_convertor("map_hash", MapHashConvertor())

SpecIdPath = Annotated[Id, Path(description="the specification's id")]
SessionIdPath = Annotated[Id, Path(description="the learning session's id")]
RobotTypePath = Annotated[Id, Path(description="the robot type's id")]
MapHashPath = Annotated[MapHash, Path(description="the map's SHA-256 content hash")]
VersionPath = Annotated[Version, Path(description="a version number, from 1")]
ProposalIdPath = Annotated[ProposalId, Path(description="the rule proposal's number in its session")]
JobIdPath = Annotated[str, Path(max_length=64, description="the style job's id, from its 202 reply")]
VersionQuery = Annotated[Version, Query(description="a version number, from 1")]
LimitQuery = Annotated[int, Query(ge=1, le=PAGE_MAX, description=f"rows of the page, 1 to {PAGE_MAX}")]
OptionalLimitQuery = Annotated[
    int | None, Query(ge=1, le=PAGE_MAX, description=f"rows of the page, 1 to {PAGE_MAX} (none: every row)")
]
VersionAfterQuery = Annotated[
    int, Query(ge=0, le=2**53, description="the cursor: the last version of the page before (0: the first page)")
]
SessionAfterQuery = Annotated[
    Id | None,
    Query(description="the cursor: the last session id of the page before (none: the first page)"),
]


T = TypeVar("T")


def link_header(example: str) -> dict[int | str, dict[str, Any]]:
    """The ``responses`` entry documenting a paged list's ``Link`` header (``example``: its form)."""
    description = f'the next page (`<{example}>; rel="next"`), while there is one'
    return {200: {"headers": {"Link": {"description": description, "schema": {"type": "string"}}}}}


def page_of(items: list[T], limit: int, path: str, cursor: Callable[[T], object], response: Response) -> list[T]:
    """The first ``limit`` of ``items`` (asked for with one more, to see whether a page follows);
    when one does, ``response`` gets the ``Link`` header naming it, ``after`` the last item's
    ``cursor``."""
    if len(items) <= limit:
        return items
    page = items[:limit]
    query = urlencode({"after": cursor(page[-1]), "limit": limit})
    response.headers["Link"] = f'<{path}?{query}>; rel="next"'
    return page
