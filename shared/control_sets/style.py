"""A driving style: demonstrations, the estimate ``w_hat`` and the learned control set ``(E, w_hat)``.

:class:`DrivingStyle` is a plain value with a stable, versioned JSON form (:meth:`to_dict`,
:meth:`from_dict`, which validates everything and names the offending field). A connection is
stored by what it means, ``[start heading 0|1, start speed level, dx, dy, end heading, end speed
level, member]``, not by an index, so a style stays readable and checkable on its own; the
trajectory family and neighbourhood it refers to are stored with it and rebuild the library
(:func:`shared.control_sets.trajectories.build_library` is deterministic).

Learning one is :mod:`shared.control_sets.learning`; this module is the document alone, so that
the gateway reads and draws a style without reaching the planner's graph code.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.control_sets.demonstrations import Demonstration
from shared.control_sets.lattice import LatticeBuilder, StyleLattice
from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.trajectories import Family, TrajectoryLibrary, build_library, check_weights
from shared.errors import InvalidInput
from shared.formats import unreadable_format
from shared.maps.grid import OccupancyGrid

STYLE_VERSION = 1
ConnectionRow = tuple[int, int, int, int, int, int, int]  # p, v, dx, dy, end heading, end speed, member
_KEYS = {
    "version",
    "name",
    "neighbourhood",
    "family",
    "weights",
    "k",
    "connections",
    "t_error",
    "solver",
    "demonstrations",
    "estimate",
}


@dataclass(frozen=True)
class DrivingStyle:
    """A robot type's (or one robot's) learned driving style (module docstring).

    Attributes
    ----------
    weights:
        ``w_hat`` over the normalised features (time, lon, lat), eq. 8.11.
    connections:
        The control set ``E``: one row ``(p, v, dx, dy, h, v', member)`` per connection.
    t_error:
        ``tau(E)`` of eq. 3.1 on the neighbourhood lattice for ``w_hat``.
    solver:
        How ``E`` was found: method, status, bound, gap, greedy_t_error, cover_t_error, seconds.
    estimate:
        How ``w_hat`` was found: samples, sigma_hat, pooling, effective_samples.
    """

    name: str
    neighbourhood: Neighbourhood
    family: Family
    weights: tuple[float, float, float]
    k: int
    connections: tuple[ConnectionRow, ...]
    t_error: float
    solver: dict[str, Any] = field(default_factory=dict)
    demonstrations: tuple[Demonstration, ...] = ()
    estimate: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-able form (stable key order and number formatting)."""
        return {
            "version": STYLE_VERSION,
            "name": self.name,
            "neighbourhood": self.neighbourhood.to_dict(),
            "family": self.family.to_dict(),
            "weights": [float(w) for w in self.weights],
            "k": self.k,
            "connections": [list(c) for c in self.connections],
            "t_error": self.t_error if math.isfinite(self.t_error) else None,
            "solver": dict(self.solver),
            "demonstrations": [d.to_dict() for d in self.demonstrations],
            "estimate": dict(self.estimate),
        }

    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON: the style's identity for storage and caches."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @classmethod
    def from_dict(cls, data: object) -> DrivingStyle:
        """Validate and load the form written by :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise InvalidInput("style", "an object", type(data).__name__)
        version = data.get("version", STYLE_VERSION)  # a style written before the field: today's
        why = unreadable_format("style", version, STYLE_VERSION)
        if why is not None:  # before the fields: a newer style's new fields are not "no such field"
            raise InvalidInput("style.version", why, version)
        data = {**data, "version": version}
        missing, extra = _KEYS - set(data), set(data) - _KEYS
        if missing:
            raise InvalidInput(f"style.{sorted(missing)[0]}", "a value (the field is required)")
        if extra:
            raise InvalidInput(f"style.{sorted(extra)[0]}", "only " + ", ".join(sorted(_KEYS)))
        if not isinstance(data["name"], str) or not data["name"].strip():
            raise InvalidInput("style.name", "a non-empty name", data["name"])
        nb = Neighbourhood.from_dict(data["neighbourhood"], "style.neighbourhood")
        fam = Family.from_dict(data["family"], "style.family")
        if not isinstance(data["weights"], list) or len(data["weights"]) != 3:
            raise InvalidInput("style.weights", "3 weights (time, lon, lat)", data["weights"])
        w = check_weights([float(v) for v in data["weights"]], "style.weights")
        k = data["k"]
        if not (isinstance(k, int) and not isinstance(k, bool) and k >= 1):
            raise InvalidInput("style.k", "a positive number of connections per start", k)
        rows = _connections(data["connections"], nb, fam, k)
        t = data["t_error"]
        if t is not None and not (isinstance(t, int | float) and t >= 1.0 - 1e-9):
            raise InvalidInput("style.t_error", "a t-error >= 1 (or null for infinite)", t)
        for key in ("solver", "estimate"):
            if not isinstance(data[key], dict):
                raise InvalidInput(f"style.{key}", "an object", data[key])
        if not isinstance(data["demonstrations"], list):
            raise InvalidInput("style.demonstrations", "a list", data["demonstrations"])
        demos = tuple(
            Demonstration.from_dict(d, f"style.demonstrations[{i}]") for i, d in enumerate(data["demonstrations"])
        )
        return cls(
            data["name"],
            nb,
            fam,
            (float(w[0]), float(w[1]), float(w[2])),
            k,
            rows,
            math.inf if t is None else float(t),
            dict(data["solver"]),
            demos,
            dict(data["estimate"]),
        )

    # -- the control set on a library ------------------------------------------------------------
    def library(self) -> TrajectoryLibrary:
        return build_library(self.neighbourhood, self.family)

    def control_set(self, library: TrajectoryLibrary) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.int64]]:
        """``(chosen, member)`` arrays over ``library``'s connections; refuses members the library finds infeasible."""
        if library.neighbourhood != self.neighbourhood or library.family != self.family:
            raise InvalidInput("library", "the neighbourhood and family the style was learned on")
        nb, conns = library.neighbourhood, library.connections
        chosen = np.zeros(conns.count, dtype=np.bool_)
        member = np.zeros(conns.count, dtype=np.int64)
        for i, (p, v, dx, dy, h, v2, m) in enumerate(self.connections):
            b = (p * nb.n_speeds + v) * nb.n_box_states + int(nb.box_state(nb.box_position(dx, dy), h, v2))
            if not library.feasible[b, m]:
                raise InvalidInput(f"style.connections[{i}]", "a member whose trajectory is feasible", m)
            chosen[b], member[b] = True, m
        return chosen, member

    def lattice(
        self,
        grid: OccupancyGrid,
        *,
        footprint_radius_m: float = 0.3,
        with_primitives: bool = True,
        builder: LatticeBuilder | None = None,
    ) -> StyleLattice:
        """The state lattice of ``grid`` with this style's control set (for rule learning: ``with_primitives``)."""
        b = builder or LatticeBuilder(grid, self.library(), footprint_radius_m=footprint_radius_m)
        chosen, member = self.control_set(b.library)
        return b.build(chosen, member, with_primitives=with_primitives)


def _connections(v: object, nb: Neighbourhood, fam: Family, k: int) -> tuple[ConnectionRow, ...]:
    if not isinstance(v, list) or not v:
        raise InvalidInput("style.connections", "a non-empty list of [p, v, dx, dy, h, v', member]", v)
    rows, seen, per_class = [], set(), np.zeros(nb.n_classes, dtype=np.int64)
    (x0, x1), (y0, y1) = nb.x_cells, nb.y_cells
    for i, row in enumerate(v):
        f = f"style.connections[{i}]"
        if not (
            isinstance(row, list) and len(row) == 7 and all(isinstance(a, int) and not isinstance(a, bool) for a in row)
        ):
            raise InvalidInput(f, "7 integers [p, v, dx, dy, h, v', member]", row)
        p, s, dx, dy, h, s2, m = row
        ok = p in (0, 1) and 0 <= s < nb.n_speeds and x0 <= dx <= x1 and y0 <= dy <= y1
        if not (ok and 0 <= h < 8 and 0 <= s2 < nb.n_speeds and 0 <= m < fam.size):
            raise InvalidInput(
                f, f"p 0|1, speed levels < {nb.n_speeds}, an offset in the box, h 0..7, member < {fam.size}", row
            )
        if (p, s, dx, dy, h, s2) in seen:
            raise InvalidInput(f, "each connection once", row)
        seen.add((p, s, dx, dy, h, s2))
        per_class[p * nb.n_speeds + s] += 1
        rows.append((p, s, dx, dy, h, s2, m))
    if int(per_class.max()) > k:
        raise InvalidInput("style.connections", f"at most k = {k} connections per start", int(per_class.max()))
    return tuple(sorted(rows))


def style_rows(library: TrajectoryLibrary, chosen: npt.ArrayLike, member: npt.ArrayLike) -> tuple[ConnectionRow, ...]:
    """The ``connections`` rows of a ``(chosen, member)`` control set on ``library``."""
    c = library.connections
    b = np.nonzero(np.asarray(chosen, dtype=np.bool_))[0]
    m = np.asarray(member, dtype=np.int64)
    return tuple(
        sorted(
            (
                int(c.start_heading[i]),
                int(c.start_speed[i]),
                int(c.dx[i]),
                int(c.dy[i]),
                int(c.end_heading[i]),
                int(c.end_speed[i]),
                int(m[i]),
            )
            for i in b
        )
    )
