"""A site from a fleet manager's own files: a map (ROS YAML or MovingAI) and optional rules."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from shared.errors import FormatError, InvalidInput
from shared.lattice.config import LatticeConfig
from shared.limits import DEFAULT_LIMITS, Limits
from shared.maps.grid import OccupancyGrid, PointOfInterest
from shared.maps.movingai import load_movingai
from shared.maps.ros import load_ros_map
from shared.rules.geojson import spec_from_geojson
from shared.rules.model import Spec
from shared.sites.site import Site, random_task_pairs, tasks_between


def load_map(path: Path, *, resolution: float = 1.0, limits: Limits = DEFAULT_LIMITS) -> OccupancyGrid:
    """``.yaml``/``.yml`` -> ROS map_server; ``.map`` -> MovingAI at ``resolution`` m per cell."""
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return load_ros_map(path, limits=limits)
    if suffix == ".map":
        return load_movingai(path, resolution=resolution, limits=limits)
    raise FormatError(str(path), "file name", "a .yaml (ROS map_server) or .map (MovingAI) file", path.suffix)


def load_spec(path: Path, grid: OccupancyGrid) -> Spec:
    """A GeoJSON specification, validated against the map's bounds."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(str(path), "file", "a readable UTF-8 GeoJSON file", str(exc)) from exc
    except json.JSONDecodeError as exc:
        raise FormatError(str(path), f"line {exc.lineno} column {exc.colno}", "valid JSON", exc.msg) from exc
    try:
        return spec_from_geojson(doc, bounds=grid.bounds)
    except InvalidInput as exc:
        raise FormatError(str(path), exc.field or "document", exc.expected or "a valid value", exc.got) from exc


def random_points_of_interest(
    grid: OccupancyGrid, n: int, rng: np.random.Generator, clearance_m: float
) -> tuple[PointOfInterest, ...]:
    """``n`` named points on free cells at least ``clearance_m`` from obstacles (seeded)."""
    free_rows, free_cols = np.nonzero(~grid.inflated_blocked_mask(clearance_m))
    if free_rows.size < 2:
        raise InvalidInput("map", f"at least two free cells {clearance_m} m away from obstacles")
    picks = rng.choice(free_rows.size, size=min(n, free_rows.size), replace=False)
    xs, ys = grid.cell_center(free_rows[picks], free_cols[picks])
    points = zip(xs.tolist(), ys.tolist(), strict=True)
    return tuple(PointOfInterest(f"p{k + 1}", x, y) for k, (x, y) in enumerate(points))


def site_from_files(
    map_path: Path,
    *,
    spec_path: Path | None,
    n_tasks: int,
    seed: int,
    resolution: float = 1.0,
    lattice: LatticeConfig | None = None,
) -> Site:
    """Map + rules from files; tasks between seeded random free points when the map names none.

    A task's end is planned from the lattice node nearest it, up to ``step_m / sqrt(2)`` away, so
    the points keep that much clearance beyond the footprint (plus a cell for the grid's rounding):
    the node of each is then free for ``lattice`` (default: :class:`LatticeConfig`'s defaults).
    """
    grid = load_map(map_path, resolution=resolution)
    spec = load_spec(spec_path, grid) if spec_path is not None else Spec((), name=f"{grid.name}-empty")
    rng = np.random.default_rng(seed)
    if len(grid.points_of_interest) < 2:
        lattice = lattice or LatticeConfig()
        clearance_m = lattice.footprint_radius_m + lattice.step_m * math.sqrt(0.5) + grid.resolution
        grid = grid.with_points_of_interest(random_points_of_interest(grid, max(2, n_tasks + 1), rng, clearance_m))
    n_pairs = len(grid.points_of_interest) * (len(grid.points_of_interest) - 1)
    return Site(grid, spec, tasks_between(grid, random_task_pairs(grid, min(n_tasks, n_pairs), rng)))
