"""Nav2 costmap filter masks converted to prefleet rules (see :mod:`shared.sites.nav2`).

A mask is read as Nav2's costmap filters read it, by map-frame position (its own size,
resolution and origin); a KeepoutFilter mask gives avoid zones, a SpeedFilter mask with its
filter info (type, base, multiplier) speed-limit zones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import shapely
from scipy import ndimage
from shapely.geometry import Polygon, box

from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.rules.model import Rule, RuleKind


def mask_polygons(
    grid: OccupancyGrid, mask: npt.NDArray[np.bool_], min_area_m2: float = 0.25, open_m: float = 0.1
) -> list[Polygon]:
    """Polygons (map-frame metres) of the 4-connected areas of ``mask``.

    Painted masks carry slivers along obstacle edges; a morphological opening with a square of
    about ``2 open_m`` metres removes them, and areas under ``min_area_m2`` are dropped. Each
    remaining area is the exact union of its cells, built from horizontal runs of cells.
    """
    it = max(0, round(open_m / grid.resolution))
    if it:
        mask = ndimage.binary_opening(mask, structure=np.ones((3, 3), dtype=bool), iterations=it)
    min_cells = max(1, math.ceil(min_area_m2 / grid.resolution**2))
    labels, _ = ndimage.label(mask)
    out: list[Polygon] = []
    ox, oy = grid.origin
    r = grid.resolution
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None:
            continue
        comp = labels[sl] == k
        if int(comp.sum()) < min_cells:
            continue
        runs = []
        for rr in range(comp.shape[0]):
            row = np.concatenate([[False], comp[rr], [False]]).astype(np.int8)
            edges = np.flatnonzero(np.diff(row))
            i = sl[0].start + rr
            for c0, c1 in zip(edges[::2], edges[1::2], strict=True):
                # every corner from integer indices, so neighbouring runs share exact coordinates
                j0, j1 = sl[1].start + c0, sl[1].start + c1
                runs.append(box(ox + j0 * r, oy + i * r, ox + j1 * r, oy + (i + 1) * r))
        merged = shapely.union_all(runs).simplify(0.0)
        parts = getattr(merged, "geoms", [merged])
        out.extend(p for p in parts if isinstance(p, Polygon) and p.area > 0)
    return out


def mask_on_map(base: OccupancyGrid, mask: OccupancyGrid, field: str) -> npt.NDArray[np.int8]:
    """A filter mask's values at the centres of the base map's cells (-1 off the mask).

    Raises
    ------
    InvalidInput
        On ``field`` when the mask's area does not overlap the map's.
    """
    (x0, y0, x1, y1), (mx0, my0, mx1, my1) = base.bounds, mask.bounds
    if min(x1, mx1) <= max(x0, mx0) or min(y1, my1) <= max(y0, my0):
        area = ", ".join(f"{v:g}" for v in (x0, y0, x1, y1))
        got = ", ".join(f"{v:g}" for v in (mx0, my0, mx1, my1))
        raise InvalidInput(field, f"a mask overlapping the map's area (x0, y0, x1, y1) = ({area}) m", f"({got}) m")
    return mask.sampled_on(base)


def keepout_rules(
    base: OccupancyGrid, keepout: OccupancyGrid, prefix: str = "keepout", *, field: str = "keepout"
) -> list[Rule]:
    """Avoid zones from a KeepoutFilter mask, read at the base map's cells (:func:`mask_on_map`)."""
    zone = (mask_on_map(base, keepout, field) >= 50) & (base.cells >= 0) & (base.cells < 50)
    return [
        Rule(f"{prefix}-{k}", RuleKind.AVOID_ZONE, poly, name=f"Keep-out {k}")
        for k, poly in enumerate(mask_polygons(base, zone), start=1)
    ]


SpeedType = Literal["percent", "absolute"]
SPEED_TYPES: tuple[SpeedType, ...] = ("percent", "absolute")


@dataclass(frozen=True)
class SpeedFilterInfo:
    """The CostmapFilterInfo of a Nav2 SpeedFilter: how a mask value becomes a speed limit.

    Attributes
    ----------
    type:
        ``percent`` (Nav2 filter type 1): ``base + multiplier m`` percent of the top speed;
        ``absolute`` (type 2): ``base + multiplier m`` m/s.
    base, multiplier:
        The filter info's ``base`` and ``multiplier`` (Nav2's example: 100 and -1, percent).
    """

    type: SpeedType = "percent"
    base: float = 100.0
    multiplier: float = -1.0

    def __post_init__(self) -> None:
        if self.type not in SPEED_TYPES:
            raise InvalidInput("speed_type", "one of " + ", ".join(SPEED_TYPES), self.type)
        for name in ("base", "multiplier"):
            if not math.isfinite(getattr(self, name)):
                raise InvalidInput(f"speed_{name}", "a finite number", getattr(self, name))

    def limit_mps(self, value: int, top_speed_mps: float) -> float | None:
        """The speed limit of mask value ``value`` (1..100) in m/s; ``None`` when it is no limit
        (Nav2: a limit of 0 or below, or above 100 %), or does not slow a robot of ``top_speed_mps``."""
        v = self.base + self.multiplier * value
        if self.type == "percent":
            return round(top_speed_mps * v / 100.0, 4) if 0 < v < 100 else None
        return round(v, 4) if 0 < v < top_speed_mps else None

    def label(self, value: int, limit_mps: float) -> str:
        if self.type == "percent":
            return f"Speed {self.base + self.multiplier * value:g}% ({limit_mps} m/s)"
        return f"Speed {limit_mps} m/s"

    def expected(self) -> str:
        """What a speed mask read with this filter info is expected to be, as an error says it."""
        if self == SpeedFilterInfo():
            values = "values 1..99 (a speed limit of 100 - value percent)"
        else:
            unit = "percent of the top speed" if self.type == "percent" else "m/s below the top speed"
            values = f"values 1..100 giving a speed limit {self.base:g} + {self.multiplier:g} x value in (0, {unit})"
        return (
            "a Nav2 SpeedFilter mask: a map_server YAML with mode: scale (or raw) whose cells on free map cells"
            f" hold {values}, in areas of at least 0.25 m²"
        )


SPEED_MASK = SpeedFilterInfo().expected()
"""What a speed mask is expected to be, as an import's error says it (Nav2's example filter info)."""


def _mask_values(cells: npt.NDArray[np.int8], free: npt.NDArray[np.bool_]) -> str:
    """The values a mask holds on free map cells, in words (what a refused speed mask had)."""
    values = sorted(int(v) for v in np.unique(cells[free]))
    shown = ",".join(str(v) for v in values[:6]) + (",…" if len(values) > 6 else "")
    got = f"values {shown or 'none'}"
    return f"a trinary mask ({got}), like a keep-out mask" if 100 in values and set(values) <= {-1, 0, 100} else got


def speed_rules(
    base: OccupancyGrid,
    speed_mask: OccupancyGrid,
    top_speed_mps: float,
    prefix: str = "speed",
    *,
    field: str = "speed",
    info: SpeedFilterInfo = SpeedFilterInfo(),
) -> list[Rule]:
    """Speed-limit zones from a SpeedFilter mask: value m -> the limit ``info`` gives it.

    Areas lying (almost) entirely on occupied base-map cells are skipped: no robot drives there.

    Parameters
    ----------
    base
        The site's map; the mask is read at its cells' centres (:func:`mask_on_map`).
    speed_mask
        The SpeedFilter mask as loaded (cells 0..100, -1 unknown).
    top_speed_mps
        The robot's top speed, m/s: a percentage is of it, and a limit at or above it no limit.
    prefix
        The rules' id prefix.
    field
        The name of the mask in errors (``speed`` over HTTP, ``--speed`` on the command line).
    info
        The mask's filter info (type, base, multiplier).

    Returns
    -------
    list[Rule]
        At least one ``speed_limit_zone``.

    Raises
    ------
    InvalidInput
        On ``field`` when the mask does not overlap the map, or when it gives no speed zone (a
        keep-out or other trinary mask, or one whose values are all no limit or on occupied
        cells): a mask given as a speed mask that limits no speed is a mistake, not a site
        without limits.
    """
    cells = mask_on_map(base, speed_mask, field)
    free = (base.cells >= 0) & (base.cells < 50)
    rules: list[Rule] = []
    for value in sorted(int(v) for v in np.unique(cells) if 0 < v <= 100):
        limit = info.limit_mps(value, top_speed_mps)
        if limit is None:
            continue
        for poly in mask_polygons(base, (cells == value) & free):
            k = len(rules) + 1
            rules.append(
                Rule(f"{prefix}-{k}", RuleKind.SPEED_LIMIT_ZONE, poly, max_speed=limit, name=info.label(value, limit))
            )
    if not rules:
        raise InvalidInput(field, info.expected(), _mask_values(cells, free))
    return rules
