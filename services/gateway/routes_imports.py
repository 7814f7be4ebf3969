"""Nav2 sites through the front door: a map with its keep-out and speed masks and route graph."""

from __future__ import annotations

import json
from typing import Annotated, Literal

from fastapi import APIRouter, File, Form, Request, UploadFile

from services.gateway.auth import MapWriter, roles_doc
from services.gateway.bus import GatewayBus
from services.gateway.guard import parse_json
from services.gateway.models import ImportReply
from services.gateway.routes_specs import lattice_form, store_map
from services.gateway.uploads import Uploads, uploads
from shared.contracts import ops
from shared.contracts import store as st
from shared.errors import AlreadyExists, FormatError, InvalidInput, NotFound
from shared.keys import check_id
from shared.rules.geojson import spec_to_geojson
from shared.sites.nav2 import Nav2Options, SpeedFilterInfo, nav2_site
from shared.sites.nav2_masks import SpeedType

router = APIRouter()


def _yaml(up: Uploads, field: str, files: list[UploadFile] | None) -> str | None:
    """Store a map file group (YAML + image); the name of its YAML."""
    if not files:
        return None
    names = [up.add(f"{field}[{i}]", f) for i, f in enumerate(files)]
    yamls = [n for n in names if n.lower().endswith((".yaml", ".yml"))]
    if len(yamls) != 1:
        raise InvalidInput(field, "one .yaml file with its image", names)
    return yamls[0]


def _refuse_taken(bus: GatewayBus, spec_id: str) -> None:
    """409 when ``spec_id`` names a specification already (spec_store refuses it again on create)."""
    try:
        bus.version(spec_id)
    except NotFound:
        return
    raise AlreadyExists("spec", spec_id)


@router.post(
    "/imports/nav2",
    tags=["maps"],
    status_code=201,
    summary="Import a Nav2 site: map, keep-out mask, speed mask, route graph -> a map and a new spec",
    description=roles_doc("map.write")
    + " Each mask is its map_server YAML with its image, read by map-frame position (its own size, resolution"
    " and origin). Keep-out areas become avoid zones, speed-mask areas speed-limit zones (`speed_type`"
    " percent or absolute m/s, `speed_base` + `speed_multiplier` x mask value, as the mask's costmap filter"
    " info says; default percent, 100, -1), route edges roads (two-way: one rule or two keep-right lanes); route nodes"
    " become points of interest. `lattice` (optional, JSON) is the site's lattice: the new spec's, and the"
    " map's when the map is new (a map stored already keeps its own).",
    response_model=ImportReply,
)
def import_nav2(
    request: Request,
    *,
    user: MapWriter,
    spec_id: Annotated[str, Form(min_length=1, max_length=64)],
    map: Annotated[list[UploadFile], File(description="the map's YAML and image")],
    keepout: Annotated[list[UploadFile] | None, File(description="KeepoutFilter mask: YAML and image")] = None,
    speed: Annotated[list[UploadFile] | None, File(description="SpeedFilter mask: YAML and image")] = None,
    graph: Annotated[UploadFile | None, File(description="Route Server graph (GeoJSON)")] = None,
    lane_width_m: Annotated[float, Form(ge=0.1, le=20)] = 1.0,
    two_way: Annotated[Literal["road", "lanes"], Form()] = "road",
    top_speed_mps: Annotated[float, Form(gt=0, le=20)] = 1.5,
    footprint_radius_m: Annotated[float, Form(ge=0, le=10)] = 0.3,
    speed_type: Annotated[SpeedType, Form(description="the speed mask's filter info type")] = "percent",
    speed_base: Annotated[float, Form(description="the speed mask's filter info base")] = 100.0,
    speed_multiplier: Annotated[float, Form(description="the speed mask's filter info multiplier")] = -1.0,
    lattice: Annotated[str | None, Form()] = None,
) -> ImportReply:
    bus: GatewayBus = request.app.state.bus
    check_id("spec_id", spec_id)
    settings = lattice_form(lattice)
    speed_info = SpeedFilterInfo(speed_type, speed_base, speed_multiplier)
    options = Nav2Options(lane_width_m, two_way, top_speed_mps, footprint_radius_m, speed_info)
    with uploads(request.app.state.limits) as up:
        main = _yaml(up, "map", map)
        assert main is not None
        base = up.grid(main)
        masks = {}
        for field, files in (("keepout", keepout), ("speed", speed)):
            name = _yaml(up, field, files)
            masks[field] = up.grid(name) if name is not None else None
        route_doc = None
        if graph is not None:
            name = up.add("graph", graph)
            raw = up.names[name].read_bytes()
            try:
                json.loads(raw)  # only for the place of a syntax error
            except json.JSONDecodeError as exc:
                raise FormatError(name, f"line {exc.lineno} column {exc.colno}", "valid JSON", exc.msg) from None
            except (RecursionError, ValueError):
                pass  # refused below with its reason
            try:
                route_doc = parse_json(raw, request.app.state.limits)
            except InvalidInput as exc:
                raise FormatError(name, "document", exc.expected or "valid JSON", exc.got) from None
    grid, spec = nav2_site(
        base, keepout=masks["keepout"], speed=masks["speed"], graph=route_doc, options=options, name=spec_id
    )
    if not spec.rules:
        raise InvalidInput("keepout", "at least one rule from a mask or a route graph")
    _refuse_taken(bus, spec_id)  # before the map is stored: a refused import stores nothing
    summary = store_map(bus, grid, settings, for_spec=True)  # the lattice is the new spec's
    version = bus.call(
        ops.SPEC_CREATE,
        st.SpecCreate(
            spec_id=spec_id,
            map_hash=summary.map_hash,
            geojson=spec_to_geojson(spec),
            author=user.name,
            message=f"imported from Nav2 ({len(spec.rules)} rules)",
            lattice=settings,
        ),
    )
    return ImportReply(map=summary, spec=version, rules=len(spec.rules))
