"""Maps and specifications."""

from __future__ import annotations

import base64
from typing import Annotated

from fastapi import APIRouter, File, Form, Request, Response, UploadFile
from pydantic import ValidationError

from services.gateway.auth import MapWriter, Reader, SpecWriter, roles_doc
from services.gateway.bus import GatewayBus
from services.gateway.guard import parse_json
from services.gateway.models import (
    CreateSpec,
    GeneratedMap,
    GenerateMap,
    MapSummary,
    MapWithCells,
    NewVersion,
    PointsOfInterest,
    Revert,
)
from services.gateway.params import (
    MapHashPath,
    OptionalLimitQuery,
    SpecIdPath,
    VersionAfterQuery,
    VersionPath,
    VersionQuery,
    link_header,
    page_of,
)
from services.gateway.uploads import uploads
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import invalid_input
from shared.contracts.common import GridMsg, LatticeSettings, PointOfInterestMsg
from shared.contracts.planner import ConstraintsReply
from shared.errors import Conflict, InvalidInput
from shared.limits import DEFAULT_LIMITS
from shared.maps.grid import OccupancyGrid
from shared.rules.geojson import spec_to_geojson
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

router = APIRouter()


def map_summary(h: str, g: OccupancyGrid, lattice: LatticeSettings, created: bool | None = None) -> MapSummary:
    return MapSummary(
        map_hash=h,
        name=g.name,
        rows=g.rows,
        cols=g.cols,
        resolution=g.resolution,
        origin=[float(g.origin[0]), float(g.origin[1])],
        points_of_interest=[PointOfInterestMsg(name=p.name, x=p.x, y=p.y, kind=p.kind) for p in g.points_of_interest],
        lattice=lattice,
        created=created,
    )


def lattice_form(text: str | None, field: str = "lattice") -> LatticeSettings | None:
    """A lattice given as a JSON form field, validated (the core checks it again on storing)."""
    if text is None or not text.strip():
        return None
    try:
        doc = parse_json(text.encode("utf-8", "surrogatepass"), DEFAULT_LIMITS)
    except InvalidInput as exc:
        raise InvalidInput(field, "a JSON object of lattice settings", exc.expected) from None
    try:
        settings = LatticeSettings.model_validate(doc, strict=False)
    except ValidationError as exc:
        raise invalid_input(exc, (field,)) from None
    settings.config()
    return settings


def store_map(
    bus: GatewayBus, grid: OccupancyGrid, lattice: LatticeSettings | None, *, for_spec: bool = False
) -> MapSummary:
    """Store ``grid``; the map as stored: one stored already keeps its name and lattice
    (``created`` false), and another ``lattice`` for it is refused (409, field ``lattice``), unless
    the lattice is ``for_spec``, a new spec's on the map: the stored map then keeps its own."""
    msg = GridMsg.of(grid)
    try:
        reply = bus.call(ops.MAP_PUT, st.MapPut(map=msg, lattice=lattice))
    except Conflict as exc:
        if not for_spec or exc.field != "lattice":
            raise
        reply = bus.call(ops.MAP_PUT, st.MapPut(map=msg))
    return map_summary(reply.map_hash, grid, reply.lattice, reply.created).model_copy(
        update={"name": reply.name, "points_of_interest": reply.pois}
    )


@router.post(
    "/maps",
    tags=["maps"],
    summary="Upload a map: ROS map_server YAML + image, or a MovingAI .map (with its lattice)",
    description=roles_doc("map.write")
    + " `lattice` (optional, JSON) is the lattice of specs created on this map. A map is stored once by"
    " its content (cells, resolution, origin): uploaded again, under any name, the answer is the stored"
    " map with its first name and its lattice and `created` false; another `lattice` for it is refused"
    " (409, field `lattice`, naming each setting that differs) and the stored map is not changed.",
    response_model=MapSummary,
)
def upload_map(
    request: Request,
    files: Annotated[list[UploadFile], File()],
    user: MapWriter,
    resolution: Annotated[float, Form(gt=0, le=100)] = 1.0,
    lattice: Annotated[str | None, Form()] = None,
) -> MapSummary:
    settings = lattice_form(lattice)
    with uploads(request.app.state.limits) as up:
        names = [up.add(f"files[{i}]", f) for i, f in enumerate(files)]
        main = [n for n in names if n.lower().endswith((".yaml", ".yml", ".map"))]
        if len(main) != 1:
            raise InvalidInput("files", "exactly one .yaml (with its image) or one .map file", names)
        grid = up.grid(main[0], resolution=resolution)
    return store_map(request.app.state.bus, grid, settings)


@router.post(
    "/maps/generate",
    tags=["maps"],
    summary="Generate a seeded warehouse map and its sample rules",
    description=roles_doc("map.write"),
    response_model=GeneratedMap,
)
def generate_map(request: Request, body: GenerateMap, user: MapWriter) -> GeneratedMap:
    site = generate_warehouse(WarehouseConfig(width_m=body.width_m, height_m=body.height_m, seed=body.seed))
    summary = store_map(request.app.state.bus, site.grid, body.lattice)
    return GeneratedMap(**summary.model_dump(), sample_spec=spec_to_geojson(site.spec))


@router.get(
    "/maps/{map_hash:map_hash}",
    tags=["maps"],
    summary="A map with its cells (int8, base64, bottom row first) and its lattice",
    description=roles_doc("read"),
    response_model=MapWithCells,
)
def get_map(request: Request, map_hash: MapHashPath, user: Reader) -> MapWithCells:
    reply = request.app.state.bus.call(ops.MAP_GET, st.MapGet(map_hash=map_hash))
    grid = reply.map.grid()
    summary = map_summary(map_hash, grid, reply.lattice)
    return MapWithCells(**summary.model_dump(), cells=base64.b64encode(grid.cells.tobytes()).decode("ascii"))


@router.put(
    "/maps/{map_hash:map_hash}/points-of-interest",
    tags=["maps"],
    summary="Replace a map's points of interest (names, x and y in metres); the map's hash stays",
    description=roles_doc("map.write") + " Names must be distinct and every point on the map.",
    response_model=MapSummary,
)
def put_points_of_interest(request: Request, map_hash: str, body: PointsOfInterest, user: MapWriter) -> MapSummary:
    bus: GatewayBus = request.app.state.bus
    bus.call(ops.MAP_POIS, st.MapPoisPut(map_hash=map_hash, pois=body.points_of_interest))
    reply = bus.call(ops.MAP_GET, st.MapGet(map_hash=map_hash))
    return map_summary(map_hash, reply.map.grid(), reply.lattice)


@router.post(
    "/specs",
    tags=["specs"],
    status_code=201,
    summary="Create a specification (version 1) from GeoJSON",
    description=roles_doc("spec.write"),
    response_model=st.SpecVersionMsg,
)
def create_spec(request: Request, body: CreateSpec, user: SpecWriter) -> st.SpecVersionMsg:
    req = st.SpecCreate(
        spec_id=body.spec_id,
        map_hash=body.map_hash,
        geojson=body.geojson,
        author=user.name,
        message=body.message or "created",
        lattice=body.lattice,
    )
    return request.app.state.bus.call(ops.SPEC_CREATE, req)  # type: ignore[no-any-return]


@router.get(
    "/specs",
    tags=["specs"],
    summary="Every specification at its latest version",
    description=roles_doc("read"),
    response_model=list[st.SpecVersionMsg],
)
def list_specs(request: Request, user: Reader) -> list[st.SpecVersionMsg]:
    return request.app.state.bus.call(ops.SPEC_LIST, st.SpecList()).versions  # type: ignore[no-any-return]


@router.get(
    "/specs/{spec_id}",
    tags=["specs"],
    summary="The latest version",
    description=roles_doc("read"),
    response_model=st.SpecVersionMsg,
)
def get_spec(request: Request, spec_id: SpecIdPath, user: Reader) -> st.SpecVersionMsg:
    return request.app.state.bus.version(spec_id)  # type: ignore[no-any-return]


@router.get(
    "/specs/{spec_id}/versions",
    tags=["specs"],
    summary="Versions, oldest first, every one or a page at a time",
    description=roles_doc("read")
    + " Without `limit`, every version. With it, at most `limit` versions after version `after` (0 unless"
    ' named); while a page follows, the reply\'s `Link` header names it (`rel="next"`). A `limit` or `after`'
    " out of range is a 422.",
    response_model=list[st.SpecVersionMsg],
    responses=link_header("/specs/ID/versions?after=N&limit=N"),
)
def list_versions(
    request: Request,
    response: Response,
    *,
    spec_id: SpecIdPath,
    user: Reader,
    limit: OptionalLimitQuery = None,
    after: VersionAfterQuery = 0,
) -> list[st.SpecVersionMsg]:
    req = st.SpecList(spec_id=spec_id, after=after, limit=None if limit is None else limit + 1)
    found: list[st.SpecVersionMsg] = request.app.state.bus.call(ops.SPEC_LIST, req).versions
    return (
        found if limit is None else page_of(found, limit, f"/specs/{spec_id}/versions", lambda v: v.version, response)
    )


@router.get(
    "/specs/{spec_id}/versions/{version}",
    tags=["specs"],
    summary="One version",
    description=roles_doc("read"),
    response_model=st.SpecVersionMsg,
)
def get_version(request: Request, spec_id: SpecIdPath, version: VersionPath, user: Reader) -> st.SpecVersionMsg:
    return request.app.state.bus.version(spec_id, version)  # type: ignore[no-any-return]


@router.get(
    "/specs/{spec_id}/versions/{version}/constraints",
    tags=["specs"],
    summary="The version's constraints on its lattice: rule, sign, bounds and unit of every weight",
    description=roles_doc("read"),
    response_model=ConstraintsReply,
)
def constraints(request: Request, spec_id: SpecIdPath, version: VersionPath, user: Reader) -> ConstraintsReply:
    bus: GatewayBus = request.app.state.bus
    v = bus.version(spec_id, version)
    return bus.planner(v.spec_id, v.version).constraints()


@router.post(
    "/specs/{spec_id}/versions",
    tags=["specs"],
    status_code=201,
    summary="A new version from GeoJSON (409 if base_version is not the latest)",
    description=roles_doc("spec.write"),
    response_model=st.SpecVersionMsg,
)
def new_version(request: Request, spec_id: SpecIdPath, body: NewVersion, user: SpecWriter) -> st.SpecVersionMsg:
    req = st.SpecUpdate(
        spec_id=spec_id,
        base_version=body.base_version,
        geojson=body.geojson,
        author=user.name,
        message=body.message or "edited",
        lattice=body.lattice,
    )
    return request.app.state.bus.call(ops.SPEC_UPDATE, req)  # type: ignore[no-any-return]


@router.get(
    "/specs/{spec_id}/diff",
    tags=["specs"],
    summary="Rules added, removed and changed from a to b, and the learned weights that changed",
    description=roles_doc("read"),
    response_model=st.SpecDiffReply,
)
def diff(request: Request, spec_id: SpecIdPath, a: VersionQuery, b: VersionQuery, user: Reader) -> st.SpecDiffReply:
    return request.app.state.bus.call(ops.SPEC_DIFF, st.SpecDiff(spec_id=spec_id, a=a, b=b))  # type: ignore[no-any-return]


@router.post(
    "/specs/{spec_id}/revert",
    tags=["specs"],
    status_code=201,
    summary="A new version whose content is an old one",
    description=roles_doc("spec.write"),
    response_model=st.SpecVersionMsg,
)
def revert(request: Request, spec_id: SpecIdPath, body: Revert, user: SpecWriter) -> st.SpecVersionMsg:
    req = st.SpecRevert(spec_id=spec_id, to_version=body.to_version, author=user.name, message=body.message)
    return request.app.state.bus.call(ops.SPEC_REVERT, req)  # type: ignore[no-any-return]
