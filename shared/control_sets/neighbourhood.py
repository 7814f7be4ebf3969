"""The lattice neighbourhood whose connections a control set chooses from (thesis 3.1.2, 8.3).

States are ``(x, y, h, v)``: a lattice position in cells, a heading ``h in 0..7`` (``h * 45``
degrees from +x) and a speed level ``v`` (index into :attr:`Neighbourhood.speeds_mps`). By the
lattice's symmetry under quarter turns every state is one of ``2 S`` *start classes*
``(h mod 2, v)`` rotated by ``h // 2`` quarter turns, so connections are enumerated from the
canonical starts ``s = (0, 0, p, v)``, ``p in {0, 1}`` (headings 0 and 45 degrees).

A *connection* ``b = (s, j)`` (thesis 3.1.2) goes from a canonical start ``s`` to a state
``j = (dx, dy, h', v')`` of the box ``V``: ``dx in x_cells``, ``dy in y_cells``, every heading
and speed. With the thesis' box (x 1..4, y -3..3, 8 headings, 3 speeds) that is
``4 * 7 * 8 * 3 = 672`` connections per start and ``6 * 672 = 4032`` in all (8.3: "up to 672
connections" per start; a connection whose every trajectory breaks the dynamic limits is dropped).

Fixture (x right, y up; ``s`` the start, ``o`` the box ``V`` for x 1..4, y -1..1)::

    y= 1  . o o o o
    y= 0  s o o o o
    y=-1  . o o o o
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput

IntArray = npt.NDArray[np.int64]
N_HEADINGS = 8


def rotate_cells(dx: npt.ArrayLike, dy: npt.ArrayLike, quarter_turns: npt.ArrayLike) -> tuple[IntArray, IntArray]:
    """Rotate integer cell offsets by ``quarter_turns * 90`` degrees counter-clockwise (elementwise)."""
    x = np.asarray(dx, dtype=np.int64)
    y = np.asarray(dy, dtype=np.int64)
    r = np.asarray(quarter_turns, dtype=np.int64) % 4
    cos = np.asarray(np.choose(r, [1, 0, -1, 0]), dtype=np.int64)
    sin = np.asarray(np.choose(r, [0, 1, 0, -1]), dtype=np.int64)
    return cos * x - sin * y, sin * x + cos * y


@dataclass(frozen=True)
class Neighbourhood:
    """The box of lattice states connections may reach, the speed levels and the cell size.

    Attributes
    ----------
    step_m:
        Cell size (distance between lattice positions) in metres.
    speeds_mps:
        Speed levels in m/s, ascending, all >= 0 (the thesis uses 3).
    x_cells, y_cells:
        Inclusive ranges of the box ``V`` in cells, in the map frame of the canonical starts.
    """

    step_m: float = 0.5
    speeds_mps: tuple[float, ...] = (0.5, 1.0, 1.5)
    x_cells: tuple[int, int] = (1, 4)
    y_cells: tuple[int, int] = (-3, 3)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.step_m) and self.step_m > 0):
            raise InvalidInput("neighbourhood.step_m", "a positive cell size in metres", self.step_m)
        s = tuple(float(v) for v in self.speeds_mps)
        if not s or any(not math.isfinite(v) or v < 0 for v in s) or any(b <= a for a, b in itertools.pairwise(s)):
            raise InvalidInput("neighbourhood.speeds_mps", "one or more ascending finite speeds >= 0 m/s", s)
        if s.count(0.0) and len(s) == 1:
            raise InvalidInput("neighbourhood.speeds_mps", "at least one moving speed", s)
        object.__setattr__(self, "speeds_mps", s)
        for name, (lo, hi) in (("x_cells", self.x_cells), ("y_cells", self.y_cells)):
            if not (isinstance(lo, int) and isinstance(hi, int) and lo <= hi and max(abs(lo), abs(hi)) <= 16):
                raise InvalidInput(
                    f"neighbourhood.{name}", "an inclusive integer range lo <= hi within -16..16", (lo, hi)
                )
        if self.x_cells[0] < 1:
            raise InvalidInput("neighbourhood.x_cells", "a box ahead of the start (x from 1 on)", self.x_cells)

    # -- sizes -----------------------------------------------------------------------------
    @property
    def n_speeds(self) -> int:
        return len(self.speeds_mps)

    @property
    def n_classes(self) -> int:
        """Start classes ``(p, v)``: 2 headings (0 and 45 degrees) times the speed levels."""
        return 2 * self.n_speeds

    @functools.cached_property
    def positions(self) -> IntArray:
        """(P, 2) cell offsets of the box ``V``, x-major (read-only)."""
        xs = np.arange(self.x_cells[0], self.x_cells[1] + 1)
        ys = np.arange(self.y_cells[0], self.y_cells[1] + 1)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        out = np.stack([gx.ravel(), gy.ravel()], axis=1).astype(np.int64)
        out.setflags(write=False)
        return out

    @property
    def states_per_position(self) -> int:
        return N_HEADINGS * self.n_speeds

    @property
    def n_box_states(self) -> int:
        """``|V|``: box positions x headings x speeds."""
        return int(self.positions.shape[0]) * self.states_per_position

    def class_of(self, heading: npt.ArrayLike, speed: npt.ArrayLike) -> IntArray:
        """Start class index ``(h mod 2) * S + v`` of states with heading ``h`` and speed level ``v``."""
        return (np.asarray(heading, dtype=np.int64) % 2) * self.n_speeds + np.asarray(speed, dtype=np.int64)

    def box_state(self, position: npt.ArrayLike, heading: npt.ArrayLike, speed: npt.ArrayLike) -> IntArray:
        """Index ``position * 8 S + h * S + v`` of box states (``position`` indexes :attr:`positions`)."""
        return (np.asarray(position, dtype=np.int64) * N_HEADINGS + np.asarray(heading, dtype=np.int64)) * (
            self.n_speeds
        ) + np.asarray(speed, dtype=np.int64)

    def box_position(self, dx: npt.ArrayLike, dy: npt.ArrayLike) -> IntArray:
        """Index into :attr:`positions` of cell offsets, or -1 outside the box."""
        x = np.asarray(dx, dtype=np.int64)
        y = np.asarray(dy, dtype=np.int64)
        (x0, x1), (y0, y1) = self.x_cells, self.y_cells
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        idx = (x - x0) * (y1 - y0 + 1) + (y - y0)
        return np.where(inside, idx, -1).astype(np.int64)

    # -- serialisation ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "step_m": self.step_m,
            "speeds_mps": list(self.speeds_mps),
            "x_cells": list(self.x_cells),
            "y_cells": list(self.y_cells),
        }

    @classmethod
    def from_dict(cls, data: object, field: str = "neighbourhood") -> Neighbourhood:
        if not isinstance(data, dict):
            raise InvalidInput(field, "an object with step_m, speeds_mps, x_cells, y_cells", type(data).__name__)
        extra = set(data) - {"step_m", "speeds_mps", "x_cells", "y_cells"}
        if extra:
            raise InvalidInput(f"{field}.{sorted(extra)[0]}", "only step_m, speeds_mps, x_cells, y_cells")
        try:
            return cls(
                step_m=float(data["step_m"]),
                speeds_mps=tuple(float(v) for v in data["speeds_mps"]),
                x_cells=_int_pair(data["x_cells"], f"{field}.x_cells"),
                y_cells=_int_pair(data["y_cells"], f"{field}.y_cells"),
            )
        except KeyError as exc:
            raise InvalidInput(f"{field}.{exc.args[0]}", "a value (the field is required)") from None
        except (TypeError, ValueError) as exc:
            raise InvalidInput(field, "numbers: step_m, a list speeds_mps, [lo, hi] cell ranges", str(exc)) from None


def _int_pair(v: object, field: str) -> tuple[int, int]:
    if not (isinstance(v, list | tuple) and len(v) == 2 and all(isinstance(a, int) for a in v)):
        raise InvalidInput(field, "two integers [lo, hi]", v)
    return (int(v[0]), int(v[1]))


@dataclass(frozen=True, eq=False)
class Connections:
    """Every connection ``b = (s, j)`` of a neighbourhood, one row each (thesis 3.1.2).

    Row ``b``: start class ``cls[b]`` (heading ``p = cls // S`` of 0 or 45 degrees, speed level
    ``v = cls % S``), end offset ``(dx, dy)`` cells, end heading ``h`` and end speed level ``v'``.
    ``target[b]`` is the box state index of ``j`` (:meth:`Neighbourhood.box_state`).
    """

    neighbourhood: Neighbourhood
    cls: IntArray
    dx: IntArray
    dy: IntArray
    end_heading: IntArray
    end_speed: IntArray

    @property
    def count(self) -> int:
        return int(self.cls.shape[0])

    @property
    def start_heading(self) -> IntArray:
        return self.cls // self.neighbourhood.n_speeds

    @property
    def start_speed(self) -> IntArray:
        return self.cls % self.neighbourhood.n_speeds

    @property
    def target(self) -> IntArray:
        nb = self.neighbourhood
        return nb.box_state(nb.box_position(self.dx, self.dy), self.end_heading, self.end_speed)

    def subset(self, index: npt.ArrayLike) -> Connections:
        i = np.asarray(index, dtype=np.int64)
        return Connections(
            self.neighbourhood, self.cls[i], self.dx[i], self.dy[i], self.end_heading[i], self.end_speed[i]
        )


def all_connections(nb: Neighbourhood) -> Connections:
    """Every (start class, box state) pair, class-major then box-state order: ``b = c |V| + j``."""
    pos = nb.positions
    n_s = nb.n_speeds
    cls, px, h, v = np.meshgrid(
        np.arange(nb.n_classes), np.arange(pos.shape[0]), np.arange(N_HEADINGS), np.arange(n_s), indexing="ij"
    )
    p = px.ravel()
    return Connections(nb, cls.ravel(), pos[p, 0], pos[p, 1], h.ravel(), v.ravel())
