"""Demonstrations, the user model and the estimate of the user's weights (thesis 8.2.1, eqs. 8.9-8.11).

A *demonstration* is a timed sequence of poses ``(t, x, y, heading, speed)`` from a start to a
goal; only its features ``f(d)`` matter (two demonstrations with equal features cost the same
for every user). From poses, with ``dt`` between samples, speeds ``v`` and unwrapped headings
``theta``: ``T = t_n - t_0``, ``J_lon = sum (dv/dt)^2 dt``, ``J_lat = sum (v dtheta/dt)^2 dt``
(the features of :mod:`shared.control_sets.trajectories`, divided by the library's scales).

User model (Assumption 1, eq. 8.9): a user with weights ``w*`` demonstrates with features
``f(d) ~ N(f(d^{w*}), sigma^2 I)``, ``d^{w*}`` the optimal path for ``w*``. The thesis writes
``N(f, sigma)`` and calls ``sigma`` the covariance; we read it as the standard deviation of each
normalised feature.

Estimate (eqs. 8.10-8.11): with ``N`` prior samples ``w_i ~ U[0, 1]^3`` and
``L_i(d) = N(f(d); f(d^{w_i}), sigma_hat^2 I)``, the posterior mean is approximated by
self-normalised importance sampling, ``w_hat = sum_i w_i L_i / sum_i L_i``. ``pooling="joint"``
multiplies the demonstrations' likelihoods, ``L_i = prod_d L_i(d)``, the Bayesian posterior
given all of ``D``, which concentrates as demonstrations accumulate. ``pooling="average"`` is eq.
8.10 as printed: the mean over demonstrations of each demonstration's posterior mean; it equals
the joint estimate for one demonstration but keeps every demonstration's prior pull however many
there are.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from shared.control_sets.lattice import StyleLattice
from shared.control_sets.recorded import check_poses, pose_problem
from shared.control_sets.trajectories import TrajectoryLibrary, check_weights, quintic
from shared.errors import Excerpt, FormatError, InvalidInput
from shared.planning.task import Pose

FloatArray = npt.NDArray[np.float64]
Pooling = Literal["joint", "average"]
POSE_COLUMNS = ("t", "x", "y", "heading", "speed")
KEPT_POSES = 500  # rows of a recording a demonstration keeps (kept_poses)
PARSE_BLOCK = 10_000  # rows read again one at a time when numpy refuses some (_read_rows)


@dataclass(frozen=True, eq=False)
class Demonstration:
    """A demonstrated drive: start pose, goal position, normalised features ``f(d)`` and (optionally) poses."""

    start: Pose
    goal: Pose
    features: FloatArray  # (3,) time, lon, lat in library units
    poses: FloatArray = field(default_factory=lambda: np.zeros((0, 5)))  # (n, 5) t s, x m, y m, rad, m/s

    def __post_init__(self) -> None:
        f = np.asarray(self.features, dtype=np.float64)
        if f.shape != (3,) or not bool(np.isfinite(f).all()):
            raise InvalidInput("demonstration.features", "3 finite features (time, lon, lat)", self.features)
        p = np.asarray(self.poses, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 5 or not bool(np.isfinite(p).all()):
            raise InvalidInput("demonstration.poses", "an (n, 5) array of finite t, x, y, heading, speed", p.shape)
        object.__setattr__(self, "features", f)
        object.__setattr__(self, "poses", p)

    def to_dict(self) -> dict[str, Any]:
        return {
            "start": [self.start.x, self.start.y, self.start.heading, self.start.speed],
            "goal": [self.goal.x, self.goal.y, self.goal.heading, self.goal.speed],
            "features": [float(v) for v in self.features],
            "poses": [[float(v) for v in row] for row in self.poses],
        }

    @classmethod
    def from_dict(cls, data: object, field: str = "demonstration") -> Demonstration:
        if not isinstance(data, dict) or set(data) != {"start", "goal", "features", "poses"}:
            raise InvalidInput(field, "an object with start, goal, features, poses", data)
        return cls(
            _pose(data["start"], f"{field}.start"),
            _pose(data["goal"], f"{field}.goal"),
            np.asarray(_floats(data["features"], f"{field}.features")),
            np.asarray([_floats(r, f"{field}.poses") for r in data["poses"]]).reshape(-1, 5),
        )


def _floats(v: object, field: str) -> list[float]:
    if not isinstance(v, list | tuple) or not all(isinstance(a, int | float) and not isinstance(a, bool) for a in v):
        raise InvalidInput(field, "a list of numbers", v)
    return [float(a) for a in v]


def _pose(v: object, field: str) -> Pose:
    if not (isinstance(v, list | tuple) and len(v) == 4):
        raise InvalidInput(field, "[x, y, heading index or null, speed level or null]", v)
    x, y, h, s = v
    if not all(isinstance(a, int | float) for a in (x, y)) or any(
        a is not None and not isinstance(a, int) for a in (h, s)
    ):
        raise InvalidInput(field, "[x, y, heading index or null, speed level or null]", v)
    return Pose(float(x), float(y), h, s)


def features_from_poses(poses: npt.ArrayLike, library: TrajectoryLibrary) -> FloatArray:
    """Normalised ``[T, J_lon, J_lat]`` of a timed pose sequence (module docstring), by finite differences.

    The poses are checked first (:func:`shared.control_sets.recorded.check_poses`: a problem is
    named ``poses[row].column``).
    """
    p = np.asarray(poses, dtype=np.float64)
    check_poses(p)
    dt = np.diff(p[:, 0])
    v = p[:, 4]
    a_lon = np.diff(v) / dt
    yaw = np.diff(np.unwrap(p[:, 3])) / dt
    a_lat = 0.5 * (v[1:] + v[:-1]) * yaw
    raw = np.array([p[-1, 0] - p[0, 0], float(np.sum(a_lon**2 * dt)), float(np.sum(a_lat**2 * dt))])
    return np.asarray(raw / library.scales, dtype=np.float64)


def demonstration_from_poses(poses: npt.ArrayLike, library: TrajectoryLibrary) -> Demonstration:
    """A demonstration from timed poses: the start is the first pose snapped to the nearest lattice
    heading and speed level, the goal the last position (any heading and speed); it keeps at most
    :data:`KEPT_POSES` of the poses (:func:`kept_poses`).

    A drive that ends less than one lattice step (``step_m``) from where it started is refused
    (field ``goal``): its start and goal are one lattice state, whose optimal drive is empty
    for every weight, so it says nothing about them.
    """
    p = np.asarray(poses, dtype=np.float64)
    f = features_from_poses(p, library)
    nb = library.neighbourhood
    apart = math.hypot(p[-1, 1] - p[0, 1], p[-1, 2] - p[0, 2])
    if apart < nb.step_m:
        raise InvalidInput(
            "goal", f"a goal at least one lattice step ({nb.step_m:g} m) from the start", Excerpt(f"{apart:.2f} m")
        )
    speeds = np.asarray(nb.speeds_mps)
    heading = round(float(p[0, 3]) / (math.pi / 4)) % 8
    start = Pose(float(p[0, 1]), float(p[0, 2]), heading, int(np.argmin(np.abs(speeds - p[0, 4]))))
    return Demonstration(start, Pose(float(p[-1, 1]), float(p[-1, 2])), f, kept_poses(p))


def kept_poses(poses: FloatArray, at_most: int = KEPT_POSES) -> FloatArray:
    """At most ``at_most`` rows of a recording, evenly spaced by row with the first and the last.

    A demonstration keeps its poses to show the drive; its features come from every row. A 100 Hz
    recording of ten minutes has 60,000 rows, 6 MB of JSON in every style learned from it, more
    than a style sent back with ``PUT`` may have and read again by every planner that builds its
    lattice; 500 rows of each of at most 50 drives stay under 3 MB.

    Parameters
    ----------
    poses:
        The recorded rows, ``(n, 5)``.
    at_most:
        How many to keep.

    Returns
    -------
    numpy.ndarray
        ``poses`` itself when it has at most ``at_most`` rows, else that many of them in order.
    """
    if len(poses) <= at_most:
        return poses
    rows = np.unique(np.linspace(0, len(poses) - 1, at_most).round().astype(np.int64))
    return poses[rows]


def parse_demonstration_csv(text: str, name: str) -> FloatArray:
    """Timed poses ``(n, 5)`` from CSV text with the header ``t,x,y,heading,speed`` (s, m, m, rad, m/s).

    A byte order mark (spreadsheets write one) and blank lines are skipped. The poses are checked
    (:func:`shared.control_sets.recorded.pose_problem`); ``name`` is the file's name in errors
    (:class:`FormatError` names the line, or the column for the drive as a whole, and what was expected).
    """
    lines = [(n, line) for n, line in enumerate(text.removeprefix("\ufeff").splitlines(), 1) if line.strip()]
    header = next(csv.reader([lines[0][1]])) if lines else []
    if [c.strip() for c in header] != list(POSE_COLUMNS):
        raise FormatError(name, f"line {lines[0][0] if lines else 1}", "the header " + ",".join(POSE_COLUMNS), header)
    rows = lines[1:]
    poses = _read_rows(rows, name)
    problem = pose_problem(poses)
    if problem is not None:
        where = (problem.column or "file") if problem.row is None else f"line {rows[problem.row][0]}"
        raise FormatError(name, where, problem.expected, problem.got)
    return poses


def _read_rows(rows: list[tuple[int, str]], name: str) -> FloatArray:
    """The numbers of ``rows`` (line number, text), in compiled code: a recording has up to
    ``limits.drive_rows`` of them, seconds of Python a row at a time. Fields may be quoted (some
    exporters quote every one). Only a block of :data:`PARSE_BLOCK` rows that the compiled reader
    refuses is read again by :func:`_rows`, which names its first line that is not 5 numbers.

    Parameters
    ----------
    rows:
        The lines after the header, blank ones left out, with their line numbers.
    name:
        The file's name in errors.

    Returns
    -------
    numpy.ndarray
        ``(len(rows), 5)`` floats.
    """
    if not rows:
        return np.zeros((0, 5))
    whole = _fast_rows([line for _, line in rows])
    if whole is not None:
        return whole
    blocks = []
    for start in range(0, len(rows), PARSE_BLOCK):
        block = rows[start : start + PARSE_BLOCK]
        fast = _fast_rows([line for _, line in block])
        blocks.append(fast if fast is not None else _rows(block, name))
    return np.concatenate(blocks)


def _fast_rows(lines: list[str]) -> FloatArray | None:
    """Rows of comma-separated (maybe quoted) numbers read by numpy; ``None`` when they are not all that."""
    try:
        values = np.loadtxt(lines, dtype=np.float64, delimiter=",", comments=None, quotechar='"', ndmin=2)
    except ValueError:
        return None
    return values if values.shape[1] == 5 else None


def _rows(rows: list[tuple[int, str]], name: str) -> FloatArray:
    values = []
    for n, line in rows:
        row = next(csv.reader([line]))
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise FormatError(name, f"line {n}", "5 numbers", ",".join(row)) from None
        if len(vals) != 5 or not all(math.isfinite(v) for v in vals):
            raise FormatError(name, f"line {n}", "5 finite numbers", ",".join(row))
        values.append(vals)
    return np.array(values, dtype=np.float64).reshape(-1, 5)


def read_demonstration_csv(path: str | Path, library: TrajectoryLibrary) -> Demonstration:
    """Read a demonstration from a CSV file (:func:`parse_demonstration_csv`) and compute its features."""
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise FormatError(name, "file", "a readable CSV file", exc.strerror) from None
    poses = parse_demonstration_csv(text, name)
    try:
        return demonstration_from_poses(poses, library)
    except InvalidInput as exc:
        raise FormatError(
            name, exc.field or "demonstration", exc.expected or "a valid demonstration", exc.got
        ) from None


def write_demonstration_csv(path: str | Path, demo: Demonstration) -> None:
    """Write a demonstration's poses in the format :func:`read_demonstration_csv` reads."""
    lines = [",".join(POSE_COLUMNS)] + [",".join(f"{v:.6g}" for v in row) for row in demo.poses]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def path_poses(lattice: StyleLattice, edges: npt.ArrayLike, start_xy: npt.ArrayLike, per_edge: int = 16) -> FloatArray:
    """Timed poses (t, x, y, heading, speed) along a lattice path, ``per_edge`` samples per trajectory.

    Along edge ``e`` at normalised time ``tau``: arc length ``s = L q(tau)``, position and heading
    from the rotated path shape at ``s``, speed ``L q'(tau) / T`` (:mod:`.trajectories`).
    """
    lib = lattice.library
    e = np.asarray(edges, dtype=np.int64)
    prim = lattice.graph.edge_primitive[e].astype(np.int64)
    b, m, r = lattice.connection[prim], lattice.member[prim], lattice.rotation[prim]
    conns, shapes, nb = lib.connections, lib.shapes, lib.neighbourhood
    fam = lib.family
    v = np.asarray(nb.speeds_mps)
    v0, v1 = v[conns.start_speed[b]], v[conns.end_speed[b]]
    vbar = np.maximum((v0 + v1) / 2, v[v > 0].min() / 2)
    f = np.asarray(fam.durations)[m % len(fam.durations)]
    q, dq, _ = quintic(f * v0 / vbar, f * v1 / vbar, per_edge + 1)
    shape = lib.shape[b, m]
    pts, tangent = shapes.points[shape], shapes.tangent[shape]
    seg = np.hypot(*np.moveaxis(np.diff(pts, axis=1), -1, 0))
    cum = np.concatenate([np.zeros((e.size, 1)), np.cumsum(seg, axis=1)], axis=1)
    out = []
    t0 = 0.0
    xy = np.asarray(start_xy, dtype=np.float64).copy()
    for k in range(e.size):
        s = q[k] * cum[k, -1]
        x = np.interp(s, cum[k], pts[k, :, 0])
        y = np.interp(s, cum[k], pts[k, :, 1])
        th = np.interp(s, cum[k], np.unwrap(tangent[k])) + r[k] * math.pi / 2
        cos, sin = [1, 0, -1, 0][r[k]], [0, 1, 0, -1][r[k]]
        px, py = xy[0] + cos * x - sin * y, xy[1] + sin * x + cos * y
        duration = float(lib.raw[b[k], m[k], 0])
        t = t0 + np.linspace(0.0, duration, per_edge + 1)
        speed = dq[k] * vbar[k] / f[k]
        rows = np.column_stack([t, px, py, th, speed])
        out.append(rows if k == 0 else rows[1:])
        t0 += duration
        xy = np.array([px[-1], py[-1]])
    return np.vstack(out) if out else np.zeros((0, 5))


@dataclass(frozen=True, eq=False)
class Estimate:
    """``w_hat`` (eq. 8.11), the prior samples, their normalised posterior weights, and the effective sample size."""

    weights: FloatArray
    samples: FloatArray
    posterior: FloatArray  # (N,) sums to 1 (joint) or the mean over demonstrations (average)
    effective_samples: float


def posterior_mean(
    samples: npt.ArrayLike,
    predicted: npt.ArrayLike,
    observed: npt.ArrayLike,
    sigma_hat: float,
    pooling: Pooling = "joint",
) -> Estimate:
    """Eq. 8.11 from prior samples ``w_i`` (N, 3), the features ``f(d^{w_i})`` each predicts for every
    demonstration (N, D, 3) and the demonstrated features (D, 3); log-likelihoods stay in logs."""
    w = np.asarray(samples, dtype=np.float64)
    pred = np.asarray(predicted, dtype=np.float64)
    obs = np.asarray(observed, dtype=np.float64)
    if not (sigma_hat > 0 and math.isfinite(sigma_hat)):
        raise InvalidInput("sigma_hat", "a positive standard deviation", sigma_hat)
    if w.ndim != 2 or w.shape[0] < 1 or pred.shape != (w.shape[0], obs.shape[0], w.shape[1]) or obs.shape[0] < 1:
        raise InvalidInput("demonstrations", "N samples, N x D predicted features and D >= 1 demonstrations")
    loglik = -0.5 * np.sum((pred - obs[None, :, :]) ** 2, axis=2) / sigma_hat**2  # (N, D)
    if pooling == "joint":
        post = _softmax(loglik.sum(axis=1))
    elif pooling == "average":
        post = np.mean([_softmax(loglik[:, d]) for d in range(obs.shape[0])], axis=0)
    else:
        raise InvalidInput("pooling", "joint or average", pooling)
    return Estimate(post @ w, w, post, float(1.0 / np.sum(post**2)))


def _softmax(x: FloatArray) -> FloatArray:
    z = np.exp(x - x.max())
    return np.asarray(z / z.sum(), dtype=np.float64)


def estimate_weights(
    demonstrations: list[Demonstration],
    optimal_features: Callable[[FloatArray], FloatArray],
    *,
    samples: int,
    sigma_hat: float,
    rng: np.random.Generator,
    pooling: Pooling = "joint",
) -> Estimate:
    """``w_hat`` of eq. 8.11: draw ``samples`` weights from ``U[0, 1]^3`` and ask ``optimal_features(w)``
    for the (D, 3) features of the optimal drives of the demonstrations' tasks under ``w``."""
    if not demonstrations:
        raise InvalidInput("demonstrations", "at least one demonstration")
    if not (isinstance(samples, int) and samples >= 1):
        raise InvalidInput("samples", "a positive number of prior samples", samples)
    w = rng.uniform(0.0, 1.0, (samples, 3))
    w[w.sum(axis=1) <= 0] = 1.0
    predicted = np.stack([optimal_features(row) for row in w])
    observed = np.stack([d.features for d in demonstrations])
    return posterior_mean(w, predicted, observed, sigma_hat, pooling)


@dataclass(frozen=True)
class SimulatedDriver:
    """A user of thesis 8.3: weights ``w*`` and demonstration noise ``sigma`` (eq. 8.9)."""

    name: str
    weights: tuple[float, float, float]
    sigma: float = 0.1

    def __post_init__(self) -> None:
        check_weights(self.weights, f"user {self.name}.weights")
        if not (self.sigma >= 0 and math.isfinite(self.sigma)):
            raise InvalidInput(f"user {self.name}.sigma", "a standard deviation >= 0", self.sigma)

    def demonstrate(
        self, optimal: FloatArray, start: Pose, goal: Pose, poses: FloatArray, rng: np.random.Generator
    ) -> Demonstration:
        """Features of the optimal drive plus ``N(0, sigma^2 I)`` noise (eq. 8.9), with its poses."""
        noisy = np.asarray(optimal, dtype=np.float64) + self.sigma * rng.standard_normal(3)
        return Demonstration(start, goal, noisy, poses)


DRIVERS = (
    SimulatedDriver("aggressive", (1.0, 0.1, 0.1)),
    SimulatedDriver("cautious", (0.1, 1.0, 1.0)),
    SimulatedDriver("moderate", (0.5, 0.5, 0.5)),
)
