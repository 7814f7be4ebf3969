"""Maps and specifications."""

from __future__ import annotations

import base64
import tempfile
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Request, UploadFile

from services.gateway.auth import ANY_ROLE, MANAGERS, AnyRole, Manager, roles_doc
from services.gateway.models import CreateSpec, GenerateMap, NewVersion, Revert
from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.rules.geojson import spec_to_geojson
from shared.sites.files import load_map
from shared.sites.warehouse import WarehouseConfig, generate_warehouse
from shared.wire import grid_from_wire, grid_to_wire

router = APIRouter()


def map_summary(h: str, g: OccupancyGrid, created: bool | None = None) -> dict[str, Any]:
    out = {
        "map_hash": h,
        "name": g.name,
        "rows": g.rows,
        "cols": g.cols,
        "resolution": g.resolution,
        "origin": list(g.origin),
        "points_of_interest": [{"name": p.name, "x": p.x, "y": p.y, "kind": p.kind} for p in g.points_of_interest],
    }
    if created is not None:
        out["created"] = created
    return out


@router.post(
    "/maps",
    tags=["maps"],
    summary="Upload a map: ROS map_server YAML + image, or a MovingAI .map",
    description=roles_doc(MANAGERS),
)
def upload_map(
    request: Request,
    files: Annotated[list[UploadFile], File()],
    user: Manager,
    resolution: Annotated[float, Form()] = 1.0,
) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for f in files:
            name = Path(f.filename or "").name
            if not name:
                raise InvalidInput("files", "files with names")
            (Path(tmp) / name).write_bytes(f.file.read())
            paths.append(Path(tmp) / name)
        main = [p for p in paths if p.suffix.lower() in (".yaml", ".yml", ".map")]
        if len(main) != 1:
            raise InvalidInput("files", "exactly one .yaml (with its image) or one .map file")
        grid = load_map(main[0], resolution=resolution)
    reply = request.app.state.bus.store("map/put", {"map": grid_to_wire(grid)})
    return map_summary(reply["map_hash"], grid, reply["created"])


@router.post(
    "/maps/generate",
    tags=["maps"],
    summary="Generate a seeded warehouse map and its sample rules",
    description=roles_doc(MANAGERS),
)
def generate_map(request: Request, body: GenerateMap, user: Manager) -> dict[str, Any]:
    site = generate_warehouse(WarehouseConfig(width_m=body.width_m, height_m=body.height_m, seed=body.seed))
    reply = request.app.state.bus.store("map/put", {"map": grid_to_wire(site.grid)})
    return {**map_summary(reply["map_hash"], site.grid, reply["created"]), "sample_spec": spec_to_geojson(site.spec)}


@router.get(
    "/maps/{map_hash}",
    tags=["maps"],
    summary="A map with its cells (int8, base64, bottom row first)",
    description=roles_doc(ANY_ROLE),
)
def get_map(request: Request, map_hash: str, user: AnyRole) -> dict[str, Any]:
    grid = grid_from_wire(request.app.state.bus.store("map/get", {"map_hash": map_hash})["map"])
    return {**map_summary(map_hash, grid), "cells": base64.b64encode(grid.cells.tobytes()).decode("ascii")}


@router.post(
    "/specs",
    tags=["specs"],
    status_code=201,
    summary="Create a specification (version 1) from GeoJSON",
    description=roles_doc(MANAGERS),
)
def create_spec(request: Request, body: CreateSpec, user: Manager) -> dict[str, Any]:
    return dict(
        request.app.state.bus.store(
            "spec/create",
            {
                "spec_id": body.spec_id,
                "map_hash": body.map_hash,
                "geojson": body.geojson,
                "author": user.name,
                "message": body.message or "created",
            },
        )["version"]
    )


@router.get(
    "/specs", tags=["specs"], summary="Every specification at its latest version", description=roles_doc(ANY_ROLE)
)
def list_specs(request: Request, user: AnyRole) -> list[dict[str, Any]]:
    return list(request.app.state.bus.store("spec/list", {})["versions"])


@router.get("/specs/{spec_id}", tags=["specs"], summary="The latest version", description=roles_doc(ANY_ROLE))
def get_spec(request: Request, spec_id: str, user: AnyRole) -> dict[str, Any]:
    return dict(request.app.state.bus.store("spec/get", {"spec_id": spec_id})["version"])


@router.get(
    "/specs/{spec_id}/versions", tags=["specs"], summary="All versions, oldest first", description=roles_doc(ANY_ROLE)
)
def list_versions(request: Request, spec_id: str, user: AnyRole) -> list[dict[str, Any]]:
    return list(request.app.state.bus.store("spec/list", {"spec_id": spec_id})["versions"])


@router.get(
    "/specs/{spec_id}/versions/{version}", tags=["specs"], summary="One version", description=roles_doc(ANY_ROLE)
)
def get_version(request: Request, spec_id: str, version: int, user: AnyRole) -> dict[str, Any]:
    return dict(request.app.state.bus.store("spec/get", {"spec_id": spec_id, "version": version})["version"])


@router.post(
    "/specs/{spec_id}/versions",
    tags=["specs"],
    status_code=201,
    summary="A new version from GeoJSON (409 if base_version is not the latest)",
    description=roles_doc(MANAGERS),
)
def new_version(request: Request, spec_id: str, body: NewVersion, user: Manager) -> dict[str, Any]:
    return dict(
        request.app.state.bus.store(
            "spec/update",
            {
                "spec_id": spec_id,
                "base_version": body.base_version,
                "geojson": body.geojson,
                "author": user.name,
                "message": body.message or "edited",
            },
        )["version"]
    )


@router.get(
    "/specs/{spec_id}/diff",
    tags=["specs"],
    summary="Rules added, removed and changed from a to b",
    description=roles_doc(ANY_ROLE),
)
def diff(request: Request, spec_id: str, a: int, b: int, user: AnyRole) -> dict[str, Any]:
    return dict(request.app.state.bus.store("spec/diff", {"spec_id": spec_id, "a": a, "b": b}))


@router.post(
    "/specs/{spec_id}/revert",
    tags=["specs"],
    status_code=201,
    summary="A new version whose content is an old one",
    description=roles_doc(MANAGERS),
)
def revert(request: Request, spec_id: str, body: Revert, user: Manager) -> dict[str, Any]:
    return dict(
        request.app.state.bus.store(
            "spec/revert",
            {"spec_id": spec_id, "to_version": body.to_version, "author": user.name, "message": body.message},
        )["version"]
    )
