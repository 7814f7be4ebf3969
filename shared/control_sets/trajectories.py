"""Trajectories of every connection and their motion features (thesis 8.1, eqs. 8.1-8.2).

The family
----------
A trajectory from pose ``(0, 0, theta0)`` at speed ``v0`` to ``(X, Y, theta1)`` at ``v1`` is a
*path* and a *speed profile*:

* path: the cubic Bezier curve with control points ``P0 = 0``, ``P1 = alpha c e(theta0)``,
  ``P2 = (X, Y) - alpha c e(theta1)``, ``P3 = (X, Y)`` (``c`` the chord, ``e`` the unit vector),
  for a tangent length ``alpha`` in :attr:`Family.tangents`. Small ``alpha`` turns late and
  sharply, large ``alpha`` turns early and wide: the family trades path length against peak
  curvature, as the thesis varies the clothoids' maximum curvature (Figure 8.1);
* speed: arc length ``s(t) = L q(t / T)`` with the quintic ``q`` that meets ``q(0) = 0``,
  ``q(1) = 1``, ``q'(0) = v0 T / L``, ``q'(1) = v1 T / L`` and ``q''(0) = q''(1) = 0``, for a
  duration ``T = f L / vbar`` with ``vbar = (v0 + v1) / 2`` and ``f`` in :attr:`Family.durations`.
  ``f = 1`` between equal speeds is constant speed; ``f > 1`` slows down in the middle,
  ``f < 1`` speeds up. Acceleration is zero where trajectories meet, so concatenations keep a
  continuous longitudinal acceleration.

Why not clothoids: one G1 clothoid between two poses has no free parameter, and the family that
trades curvature against length (clothoid-arc-clothoid with bounded curvature and sharpness)
needs per-connection root finding on Fresnel integrals. The Bezier family gives that trade-off
in closed form, vectorised over all connections at once, is smooth (C-infinity within a
trajectory, tangent-continuous where trajectories meet), and contains the lattice's existing
arc primitives (``alpha = 1``).

Features (per trajectory, all *sums* over a path, eq. 8.3)
-----------------------------------------------------------
``T`` travel time (s); ``J_lon = int a_lon^2 dt`` and ``J_lat = int a_lat^2 dt`` (m^2/s^3)
with ``a_lon = ds/dt^2`` and ``a_lat = v^2 kappa``. Integrated squares rather than peaks keep a
path's cost the sum of its edges' costs, so the lattice is a weighted graph, Dijkstra is exact
and the t-error (eq. 3.1) is defined. The peaks ``max |a_lon|`` and ``max |a_lat|`` (m/s^2) are
kept as *maximum* features (a path's peak is the largest of its trajectories', eq. 8.3) and
describe a style. A trajectory is feasible when its path has no cusp, it never reverses, never
exceeds the top speed level and stays within :attr:`Family.max_lon_mps2` and
:attr:`Family.max_lat_mps2`.

Costs (eqs. 8.1, 8.2) use features divided by :attr:`TrajectoryLibrary.scales`, the median of
each feature over all feasible trajectories, so weights in ``[0, 1]^3`` are comparable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.control_sets.neighbourhood import Connections, Neighbourhood, all_connections
from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
FEATURES = ("time", "lon", "lat")  # the cost features: sums over a path
PEAKS = ("peak_lon", "peak_lat")  # descriptive features: maxima over a path
_NU = 129  # curve parameter samples per path shape
_NT = 65  # time samples per speed profile


@dataclass(frozen=True)
class Family:
    """The trajectory family and the dynamic limits (see the module docstring)."""

    tangents: tuple[float, ...] = (0.3, 0.5, 0.75, 1.0)
    durations: tuple[float, ...] = (0.8, 0.9, 1.0, 1.15, 1.35, 1.6, 2.0)
    max_lon_mps2: float = 1.5
    max_lat_mps2: float = 2.0

    def __post_init__(self) -> None:
        for name, values in (("tangents", self.tangents), ("durations", self.durations)):
            v = tuple(float(a) for a in values)
            if not v or len(v) > 32 or any(not math.isfinite(a) or a <= 0 for a in v):
                raise InvalidInput(f"family.{name}", "1 to 32 positive numbers", values)
            object.__setattr__(self, name, v)
        for name in ("max_lon_mps2", "max_lat_mps2"):
            a = getattr(self, name)
            if not (math.isfinite(a) and a > 0):
                raise InvalidInput(f"family.{name}", "a positive acceleration in m/s^2", a)

    @property
    def size(self) -> int:
        """Members per connection: tangent lengths x durations."""
        return len(self.tangents) * len(self.durations)

    def to_dict(self) -> dict[str, Any]:
        return {
            "tangents": list(self.tangents),
            "durations": list(self.durations),
            "max_lon_mps2": self.max_lon_mps2,
            "max_lat_mps2": self.max_lat_mps2,
        }

    @classmethod
    def from_dict(cls, data: object, field: str = "family") -> Family:
        keys = {"tangents", "durations", "max_lon_mps2", "max_lat_mps2"}
        if not isinstance(data, dict) or set(data) != keys:
            raise InvalidInput(field, "an object with exactly " + ", ".join(sorted(keys)), data)
        try:
            return cls(
                tuple(float(a) for a in data["tangents"]),
                tuple(float(a) for a in data["durations"]),
                float(data["max_lon_mps2"]),
                float(data["max_lat_mps2"]),
            )
        except (TypeError, ValueError) as exc:
            raise InvalidInput(field, "lists of numbers and two accelerations", str(exc)) from None


def bezier(
    dx_m: FloatArray, dy_m: FloatArray, th0: FloatArray, th1: FloatArray, alpha: FloatArray, *, n: int = _NU
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Points (..., n, 2), tangent angles (..., n) and signed curvature (..., n) 1/m of Bezier paths.

    ``kappa = (x' y'' - y' x'') / |B'|^3`` at ``n`` evenly spaced curve parameters.
    """
    u = np.linspace(0.0, 1.0, n)
    chord = np.hypot(dx_m, dy_m)
    a = (alpha * chord)[..., None]
    p1 = np.stack([a[..., 0] * np.cos(th0), a[..., 0] * np.sin(th0)], axis=-1)
    p3 = np.stack([dx_m, dy_m], axis=-1)
    p2 = p3 - np.stack([a[..., 0] * np.cos(th1), a[..., 0] * np.sin(th1)], axis=-1)
    b1, b2, b3 = 3 * u * (1 - u) ** 2, 3 * u**2 * (1 - u), u**3
    pts = b1[:, None] * p1[..., None, :] + b2[:, None] * p2[..., None, :] + b3[:, None] * p3[..., None, :]
    d1 = (
        (3 * (1 - u) ** 2)[:, None] * p1[..., None, :]
        + (6 * u * (1 - u))[:, None] * (p2 - p1)[..., None, :]
        + (3 * u**2)[:, None] * (p3 - p2)[..., None, :]
    )
    d2 = (6 * (1 - u))[:, None] * (p2 - 2 * p1)[..., None, :] + (6 * u)[:, None] * (p3 - 2 * p2 + p1)[..., None, :]
    speed = np.hypot(d1[..., 0], d1[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / speed**3
    return pts, np.arctan2(d1[..., 1], d1[..., 0]), np.where(np.isfinite(kappa), kappa, np.inf)


def quintic(m0: FloatArray, m1: FloatArray, n: int = _NT) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``q, q', q''`` (..., n) on ``tau in [0, 1]`` of the speed-profile quintic (module docstring).

    ``q = H5 + m0 H1 + m1 H4`` with the quintic Hermite basis ``H5 = 10 t^3 - 15 t^4 + 6 t^5``
    (value at 1), ``H1 = t - 6 t^3 + 8 t^4 - 3 t^5`` (slope at 0), ``H4 = -4 t^3 + 7 t^4 - 3 t^5``
    (slope at 1); both second derivatives vanish at the ends.
    """
    t = np.linspace(0.0, 1.0, n)
    h5 = (10 * t**3 - 15 * t**4 + 6 * t**5, 30 * t**2 - 60 * t**3 + 30 * t**4, 60 * t - 180 * t**2 + 120 * t**3)
    h1 = (t - 6 * t**3 + 8 * t**4 - 3 * t**5, 1 - 18 * t**2 + 32 * t**3 - 15 * t**4, -36 * t + 96 * t**2 - 60 * t**3)
    h4 = (-4 * t**3 + 7 * t**4 - 3 * t**5, -12 * t**2 + 28 * t**3 - 15 * t**4, -24 * t + 84 * t**2 - 60 * t**3)
    a, b = np.asarray(m0)[..., None], np.asarray(m1)[..., None]
    q, dq, ddq = (h5[k] + a * h1[k] + b * h4[k] for k in range(3))
    return q, dq, ddq


def _trapezoid(y: FloatArray, dx: FloatArray | float) -> FloatArray:
    return np.asarray(np.trapezoid(y, axis=-1) * dx / (y.shape[-1] - 1), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Shapes:
    """Path shapes: one per (start heading class, end offset, end heading, tangent length)."""

    points: FloatArray  # (n_shapes, _NU, 2) metres from the start
    tangent: FloatArray  # (n_shapes, _NU) radians
    length: FloatArray  # (n_shapes,) metres
    kappa_s: FloatArray  # (n_shapes, _NU) curvature at evenly spaced arc-length fractions
    regular: npt.NDArray[np.bool_]  # (n_shapes,) no cusp: the tangent never vanishes nor jumps


@dataclass(frozen=True, eq=False)
class TrajectoryLibrary:
    """Every family member of every connection: features, feasibility, shapes (eqs. 8.1-8.2).

    Member ``m = a * len(durations) + f`` of connection ``b`` is tangent length ``a`` and duration
    factor ``f``; its path is ``shapes[shape[b, m]]``.
    """

    neighbourhood: Neighbourhood
    family: Family
    connections: Connections
    raw: FloatArray  # (B, M, 3) time s, lon and lat m^2/s^3
    peaks: FloatArray  # (B, M, 2) max |a_lon|, max |a_lat| m/s^2
    top_speed: FloatArray  # (B, M) m/s
    feasible: npt.NDArray[np.bool_]  # (B, M)
    shape: IntArray  # (B, M)
    shapes: Shapes
    scales: FloatArray  # (3,)

    @property
    def features(self) -> FloatArray:
        """(B, M, 3) features divided by :attr:`scales` (dimensionless)."""
        return self.raw / self.scales

    @property
    def usable(self) -> npt.NDArray[np.bool_]:
        """Connections with at least one feasible member."""
        return np.asarray(self.feasible.any(axis=1), dtype=np.bool_)

    def optimal_members(self, w: npt.ArrayLike) -> tuple[IntArray, FloatArray]:
        """``argmin_m phi(T_bm) . w`` and ``c_b^*(w)`` of every connection (eq. 8.2; inf if none feasible)."""
        wv = check_weights(w)
        cost = np.where(self.feasible, self.features @ wv, np.inf)
        best = np.argmin(cost, axis=1)
        return best.astype(np.int64), cost[np.arange(cost.shape[0]), best]


def check_weights(w: npt.ArrayLike, field: str = "weights") -> FloatArray:
    """Validate a motion-feature weight vector: 3 finite numbers >= 0, not all 0 (thesis: [0, 1]^n)."""
    wv = np.asarray(w, dtype=np.float64)
    if wv.shape != (len(FEATURES),) or not bool(np.isfinite(wv).all()) or bool((wv < 0).any()) or wv.sum() <= 0:
        raise InvalidInput(field, "3 finite weights >= 0 (time, lon, lat), not all 0", w)
    return wv


def _shapes(nb: Neighbourhood, fam: Family) -> tuple[Shapes, IntArray]:
    """All shapes and the index ``(p, position, h) -> shape`` of tangent length 0 (add ``a``)."""
    pos = nb.positions
    p, q, h, a = np.meshgrid(
        np.arange(2), np.arange(pos.shape[0]), np.arange(8), np.arange(len(fam.tangents)), indexing="ij"
    )
    dx, dy = pos[q.ravel(), 0] * nb.step_m, pos[q.ravel(), 1] * nb.step_m
    th0, th1 = p.ravel() * math.pi / 4, h.ravel() * math.pi / 4
    alpha = np.asarray(fam.tangents)[a.ravel()]
    pts, tangent, kappa = bezier(dx.astype(np.float64), dy.astype(np.float64), th0, th1, alpha)
    seg = np.hypot(*np.moveaxis(np.diff(pts, axis=1), -1, 0))
    # a cusp (the curve stops and reverses, e.g. collinear control points) has zero curvature
    # but is no forward motion: refuse shapes whose sampled tangent turns by more than 22.5 degrees
    # between neighbouring samples or whose steps shrink below 2 % of the mean step
    turn = np.abs(np.angle(np.exp(1j * np.diff(tangent, axis=1))))
    regular = (turn.max(axis=1) <= math.pi / 8) & (seg.min(axis=1) >= 0.02 * seg.mean(axis=1))
    cum = np.concatenate([np.zeros((seg.shape[0], 1)), np.cumsum(seg, axis=1)], axis=1)
    length = cum[:, -1]
    frac = np.linspace(0.0, 1.0, _NU)
    kappa_s = np.stack([np.interp(frac * length[i], cum[i], kappa[i]) for i in range(length.size)])
    base = (np.arange(2)[:, None, None] * pos.shape[0] + np.arange(pos.shape[0])[None, :, None]) * 8
    index = ((base + np.arange(8)[None, None, :]) * len(fam.tangents)).astype(np.int64)
    return Shapes(pts, tangent, length, kappa_s, regular), index


def build_library(nb: Neighbourhood, family: Family | None = None) -> TrajectoryLibrary:
    """Compute every member's features for every connection of ``nb`` (numpy, no per-connection loop).

    Per member: ``T = f L / vbar``; ``v = L q' / T``; ``a_lon = L q'' / T^2``;
    ``a_lat = v^2 kappa(L q)``; ``J = T int_0^1 a^2 dtau`` by the trapezoid rule on 65 samples.
    """
    fam = family or Family()
    conns = all_connections(nb)
    shapes, index = _shapes(nb, fam)
    v = np.asarray(nb.speeds_mps)
    moving = v[v > 0]
    n_s, n_a, n_f = nb.n_speeds, len(fam.tangents), len(fam.durations)
    # speed profiles per (v0, v1, f): shape-independent in normalised time
    va, vb, fi = np.meshgrid(np.arange(n_s), np.arange(n_s), np.arange(n_f), indexing="ij")
    v0, v1 = v[va], v[vb]
    vbar = np.maximum((v0 + v1) / 2, moving.min() / 2)
    f = np.asarray(fam.durations)[fi]
    q, dq, ddq = quintic(f * v0 / vbar, f * v1 / vbar)  # (S, S, F, NT)
    pos_index = nb.box_position(conns.dx, conns.dy)
    shape0 = index[conns.start_heading, pos_index, conns.end_heading]  # (B,)
    shape = (shape0[:, None, None] + np.arange(n_a)[None, :, None]).repeat(n_f, axis=2).reshape(conns.count, -1)
    prof = (conns.start_speed * n_s + conns.end_speed)[:, None, None] * n_f + np.arange(n_f)[None, None, :]
    prof = np.broadcast_to(prof, (conns.count, n_a, n_f)).reshape(conns.count, -1)
    profiles = (q.reshape(-1, _NT), dq.reshape(-1, _NT), ddq.reshape(-1, _NT), vbar.reshape(-1), f.reshape(-1))
    parts = [_members(shapes, profiles, shape[c : c + 256], prof[c : c + 256]) for c in range(0, conns.count, 256)]
    raw, peaks, top, monotone = (np.concatenate([part[i] for part in parts]) for i in range(4))
    feasible = (
        monotone
        & shapes.regular[shape]
        & (top <= v.max() + 1e-9)
        & (peaks[..., 0] <= fam.max_lon_mps2 + 1e-9)
        & (peaks[..., 1] <= fam.max_lat_mps2 + 1e-9)
        & np.isfinite(raw).all(axis=-1)
    )
    ok = raw[feasible]
    if ok.shape[0] == 0:
        raise InvalidInput("family", "limits that leave at least one feasible trajectory")
    scales = np.array([np.median(ok[:, i][ok[:, i] > 0]) if (ok[:, i] > 0).any() else 1.0 for i in range(3)])
    return TrajectoryLibrary(nb, fam, conns, raw, peaks, top, feasible, shape.astype(np.int64), shapes, scales)


def _members(
    shapes: Shapes,
    profiles: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    shape: IntArray,
    prof: IntArray,
) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """Features, peaks, top speed and no-reversing flag of members given by shape and profile ids."""
    q, dq, ddq, vbar, f = (x[prof] for x in profiles)
    length = shapes.length[shape]
    duration = f * length / vbar
    speed = dq * (vbar / f)[..., None]
    a_lon = ddq * (vbar**2 / (f**2 * length))[..., None]
    k_pos = np.clip(q, 0.0, 1.0) * (_NU - 1)
    lo = np.minimum(np.floor(k_pos).astype(np.int64), _NU - 2)
    wt = k_pos - lo
    ks = shapes.kappa_s[shape]
    kappa = np.take_along_axis(ks, lo, axis=-1) * (1 - wt) + np.take_along_axis(ks, lo + 1, axis=-1) * wt
    with np.errstate(invalid="ignore", over="ignore"):
        a_lat = speed**2 * kappa
        raw = np.stack([duration, _trapezoid(a_lon**2, duration), _trapezoid(a_lat**2, duration)], axis=-1)
        peaks = np.stack([np.abs(a_lon).max(axis=-1), np.abs(a_lat).max(axis=-1)], axis=-1)
    return raw, peaks, speed.max(axis=-1), np.asarray(dq.min(axis=-1) >= -1e-9, dtype=np.bool_)
