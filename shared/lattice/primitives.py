"""Motion primitives of the state lattice and of the roadmap grid.

Headings are 8 directions, ``h * 45`` degrees counter-clockwise from +x. A primitive from
heading ``h`` and speed level ``s`` is one of

* **straight**: one lattice step along ``h`` (``step`` or ``sqrt(2) step`` metres), ending at
  speed level ``s' in {s-1, s, s+1}`` (not ``0 -> 0``); duration ``L / ((v_s + v_s') / 2)``;
  ending at level 0 is the *stop* primitive;
* **arc**: a 45-degree turn to ``h +- 1`` at constant moving speed ``v_s <= v_turn``; from a
  cardinal heading it ends at ``(2, +-1)`` steps (rotated), from a diagonal heading at ``(1, 2)``
  or ``(2, 1)``; the path is the cubic Hermite curve between the two poses with tangent
  lengths equal to the chord, duration ``L / v_s``;
* **rotate**: at level 0, turn in place to ``h +- 1`` in ``(pi/4) / omega`` seconds.

Roadmap *moves* (thesis ch. 4-6) go to one of 8 neighbours at each configured speed; the
same move at different speeds gives parallel edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.lattice.config import LatticeConfig, RoadmapConfig

HEADING_STEPS: tuple[tuple[int, int], ...] = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1))
STRAIGHT, ARC, ROTATE, MOVE = 0, 1, 2, 3
TRAJECTORY = 4  # a trajectory of a learned control set (shared.control_sets)
KIND_NAMES = ("straight", "arc", "rotate", "move", "trajectory")
_DENSE = 65  # points of the dense polyline kept per geometry


def rotate_steps(v: tuple[int, int], quarter_turns: int) -> tuple[int, int]:
    """Rotate an integer step vector by ``quarter_turns`` x 90 degrees counter-clockwise."""
    x, y = v
    for _ in range(quarter_turns % 4):
        x, y = -y, x
    return (x, y)


@dataclass(frozen=True, eq=False)
class Geometry:
    """The shape of a motion: displacement in lattice steps and a dense polyline in metres."""

    steps: tuple[int, int]
    polyline: npt.NDArray[np.float64]  # (_DENSE, 2) metres from the start position
    tangents: npt.NDArray[np.float64]  # (_DENSE,) radians, NaN for motions in place
    length: float


def _hermite(d: tuple[float, float], th0: float, th1: float) -> Geometry:
    u = np.linspace(0.0, 1.0, _DENSE)
    chord = math.hypot(*d)
    m0 = chord * np.array([math.cos(th0), math.sin(th0)])
    m1 = chord * np.array([math.cos(th1), math.sin(th1)])
    p1 = np.array(d)
    h10, h01, h11 = u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    pts = np.outer(h10, m0) + np.outer(h01, p1) + np.outer(h11, m1)
    dh10, dh01, dh11 = 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
    der = np.outer(dh10, m0) + np.outer(dh01, p1) + np.outer(dh11, m1)
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return Geometry((0, 0), pts, np.arctan2(der[:, 1], der[:, 0]), length)


def straight_geometry(steps: tuple[int, int], step_m: float) -> Geometry:
    """A straight move by ``steps`` lattice steps: the segment from (0, 0) to ``steps * step_m`` metres.

    Parameters
    ----------
    steps : tuple of int
        ``(dx, dy)`` in lattice steps.
    step_m : float
        Metres per lattice step.

    Returns
    -------
    Geometry
        A dense polyline along the segment, its constant tangent ``atan2(dy, dx)`` in radians and
        its length ``step_m * hypot(dx, dy)`` in metres.
    """
    d = (steps[0] * step_m, steps[1] * step_m)
    u = np.linspace(0.0, 1.0, _DENSE)
    pts = np.outer(u, d)
    tangent = np.full(_DENSE, math.atan2(d[1], d[0]))
    return Geometry(steps, pts, tangent, math.hypot(*d))


def arc_geometry(h: int, turn: int, step_m: float) -> Geometry:
    """45-degree arc from heading ``h`` to ``h + turn`` (turn = +1 left, -1 right)."""
    if h % 2 == 0:
        local = (2, 1) if turn > 0 else (2, -1)
        steps = rotate_steps(local, h // 2)
    else:
        local = (1, 2) if turn > 0 else (2, 1)
        steps = rotate_steps(local, (h - 1) // 2)
    g = _hermite((steps[0] * step_m, steps[1] * step_m), h * math.pi / 4, (h + turn) * math.pi / 4)
    return Geometry(steps, g.polyline, g.tangents, g.length)


def in_place_geometry() -> Geometry:
    """A turn on the spot: every point at (0, 0), tangents NaN (undefined), length 0 m."""
    return Geometry((0, 0), np.zeros((_DENSE, 2)), np.full(_DENSE, np.nan), 0.0)


@dataclass(frozen=True, eq=False)
class PrimitiveTable:
    """All primitives, one row each; ``geometry[p]`` indexes :attr:`geometries`."""

    start_heading: npt.NDArray[np.int64]
    start_speed: npt.NDArray[np.int64]
    end_heading: npt.NDArray[np.int64]
    end_speed: npt.NDArray[np.int64]
    kind: npt.NDArray[np.int64]
    geometry: npt.NDArray[np.int64]
    duration: npt.NDArray[np.float64]
    max_speed: npt.NDArray[np.float64]
    geometries: tuple[Geometry, ...]
    sample_xy: npt.NDArray[np.float64]  # (P, K, 2) metres, at motion fractions (k+1)/K
    sample_tangent: npt.NDArray[np.float64]  # (P, K) radians (NaN in place)

    @property
    def count(self) -> int:
        return int(self.kind.shape[0])

    @property
    def length(self) -> npt.NDArray[np.float64]:
        return np.array([self.geometries[g].length for g in self.geometry], dtype=np.float64)

    @property
    def steps(self) -> npt.NDArray[np.int64]:
        return np.array([self.geometries[g].steps for g in self.geometry], dtype=np.int64).reshape(-1, 2)


def _samples(g: Geometry, k: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Points and tangents at arc-length fractions (j+1)/k of a geometry."""
    seg = np.hypot(*np.diff(g.polyline, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0.0:
        return np.repeat(g.polyline[-1:], k, axis=0), np.full(k, np.nan)
    target = cum[-1] * np.arange(1, k + 1) / k
    x = np.interp(target, cum, g.polyline[:, 0])
    y = np.interp(target, cum, g.polyline[:, 1])
    idx = np.clip(np.searchsorted(cum, target), 1, len(cum) - 1)
    return np.stack([x, y], axis=1), g.tangents[idx]


def _table(
    rows: list[tuple[int, int, int, int, int, int, float, float]], geoms: list[Geometry], k: int
) -> PrimitiveTable:
    a = np.array([r[:6] for r in rows], dtype=np.int64)
    samples = [_samples(geoms[r[5]], k) for r in rows]
    return PrimitiveTable(
        start_heading=a[:, 0],
        start_speed=a[:, 1],
        end_heading=a[:, 2],
        end_speed=a[:, 3],
        kind=a[:, 4],
        geometry=a[:, 5],
        duration=np.array([r[6] for r in rows], dtype=np.float64),
        max_speed=np.array([r[7] for r in rows], dtype=np.float64),
        geometries=tuple(geoms),
        sample_xy=np.stack([s[0] for s in samples]),
        sample_tangent=np.stack([s[1] for s in samples]),
    )


def primitive_table(
    rows: list[tuple[int, int, int, int, int, int, float, float]], geometries: list[Geometry], feature_samples: int
) -> PrimitiveTable:
    """A table from rows ``(start heading, start speed, end heading, end speed, kind, geometry index,
    duration s, top speed m/s)`` and their geometries, sampled at ``feature_samples`` points each."""
    return _table(rows, geometries, feature_samples)


def lattice_primitives(cfg: LatticeConfig) -> PrimitiveTable:
    """The lattice control set for ``cfg`` (see the module docstring)."""
    v = cfg.speeds_mps
    geoms: list[Geometry] = []
    straight_id, arc_id, rot_id = {}, {}, None
    for h in range(8):
        straight_id[h] = len(geoms)
        geoms.append(straight_geometry(HEADING_STEPS[h], cfg.step_m))
        for turn in (1, -1):
            arc_id[h, turn] = len(geoms)
            geoms.append(arc_geometry(h, turn, cfg.step_m))
    rot_id = len(geoms)
    geoms.append(in_place_geometry())
    rows: list[tuple[int, int, int, int, int, int, float, float]] = []
    for h in range(8):
        length = geoms[straight_id[h]].length
        for s in range(len(v)):
            for s2 in (s - 1, s, s + 1):
                if 0 <= s2 < len(v) and not (s == 0 and s2 == 0):
                    rows.append(
                        (h, s, h, s2, STRAIGHT, straight_id[h], length / ((v[s] + v[s2]) / 2), max(v[s], v[s2]))
                    )
            if s > 0 and v[s] <= cfg.max_turn_speed_mps + 1e-12:
                for turn in (1, -1):
                    g = arc_id[h, turn]
                    rows.append((h, s, (h + turn) % 8, s, ARC, g, geoms[g].length / v[s], v[s]))
        if cfg.rotate_rad_s > 0:
            for turn in (1, -1):
                rows.append((h, 0, (h + turn) % 8, 0, ROTATE, rot_id, (math.pi / 4) / cfg.rotate_rad_s, 0.0))
    return _table(rows, geoms, cfg.feature_samples)


def roadmap_primitives(cfg: RoadmapConfig) -> PrimitiveTable:
    """4- or 8-connected moves, one per (direction, speed): parallel edges differ only in speed."""
    directions = range(0, 8, 2) if cfg.connectivity == 4 else range(8)
    geoms = [straight_geometry(HEADING_STEPS[d], cfg.step_m) for d in directions]
    rows = [
        (0, 0, 0, 0, MOVE, k, geoms[k].length / speed, speed) for k in range(len(geoms)) for speed in cfg.speeds_mps
    ]
    return _table(rows, geoms, cfg.feature_samples)
