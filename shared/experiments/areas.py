"""Random area specifications and the set-ups of the chapter 6 and 7 experiments.

An *area* is an axis-aligned rectangle of 2-8 m sides inside the map; each becomes one penalty
constraint measured in metres driven inside it (feature mode ``length``, as the thesis'
*Mobile* features), so a weight is seconds per metre. Chapter 6 learns area weights in
``[0, w_max]`` with the time weight fixed to 1 (specification revision, Problem 3); chapter 7
learns all weights including time's on the positive unit sphere (Problem 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import box
from shapely.ops import unary_union

from shared.errors import PrefleetError
from shared.experiments.probabilistic import PlannerOracle, presampled_pool
from shared.lattice.graph import MotionGraph
from shared.learning.probabilistic.candidates import Pool
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.rules.features import feature_matrix
from shared.rules.model import Rule, RuleKind, Spec
from shared.sites.site import Site

FloatArray = npt.NDArray[np.float64]


def random_areas(site: Site, n: int, rng: np.random.Generator) -> Spec:
    """``n`` rectangles of 2-8 m sides placed uniformly inside the map."""
    g = site.grid
    (x0, y0), w, h = g.origin, g.cols * g.resolution, g.rows * g.resolution
    rules = []
    for k in range(n):
        sx, sy = rng.uniform(2.0, 8.0, 2)
        cx, cy = rng.uniform(x0 + sx / 2, x0 + w - sx / 2), rng.uniform(y0 + sy / 2, y0 + h - sy / 2)
        rules.append(
            Rule(f"area-{k + 1}", RuleKind.AVOID_ZONE, box(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2))
        )
    return Spec(tuple(rules), f"{n}-areas")


def coverage(site: Site, spec: Spec) -> float:
    """Share of the map's free area inside at least one area (the thesis quotes 33 % and 73 %)."""
    g = site.grid
    rows, cols = np.nonzero(g.cells == 0)  # bottom row first
    if rows.size == 0:
        return 0.0
    x = g.origin[0] + (cols + 0.5) * g.resolution
    y = g.origin[1] + (rows + 0.5) * g.resolution
    union = unary_union([r.polygon for r in spec.rules])
    return float(np.mean(shapely.contains_xy(union, x, y)))


@dataclass
class Setup:
    """One specification on the roadmap with its drivable tasks and, per task, a pre-sampled pool."""

    name: str
    planner: InProcessPlanner
    tasks: list[Task]
    lower: FloatArray
    upper: FloatArray
    pools: list[Pool]
    coverage: float

    def oracle(self, task: int) -> PlannerOracle:
        return PlannerOracle(self.planner, self.tasks[task], self.lower, self.upper)


def build_setup(
    site: Site,
    graph: MotionGraph,
    *,
    areas: int,
    n_tasks: int,
    rng: np.random.Generator,
    presample: int,
    revision: bool,
    w_max: float = 5.0,
) -> Setup:
    """Areas, tasks and pools; ``revision`` fixes the time weight to 1 and bounds areas by ``w_max`` s/m.

    Tasks: of the site's eight longest drivable start-goal pairs, the ``n_tasks`` with the most
    non-equivalent paths in their pools (a task that meets few areas teaches little).
    """
    spec = random_areas(site, areas, rng)
    planner = InProcessPlanner(graph, feature_matrix(graph, spec, mode="length"))
    d = planner.dim
    if revision:
        lower, upper = np.append(np.zeros(d), 1.0), np.append(np.full(d, w_max), 1.0)
    else:
        lower, upper = np.append(np.zeros(d), 0.05), np.ones(d + 1)
    tasks: list[Task] = []
    length = [-np.hypot(t.goal.x - t.start.x, t.goal.y - t.start.y) for t in site.tasks]
    for k in np.argsort(length, kind="stable"):
        t = site.tasks[int(k)]
        try:
            planner.plan(t, np.zeros(d))
        except PrefleetError:
            continue
        tasks.append(t)
        if len(tasks) == max(8, n_tasks):
            break
    setup = Setup(f"{areas} areas", planner, tasks, lower, upper, [], coverage(site, spec))
    pools = [presampled_pool(setup.oracle(i), presample, rng) for i in range(len(tasks))]
    keep = sorted(np.argsort([-p.n for p in pools], kind="stable")[:n_tasks].tolist())
    setup.tasks, setup.pools = [tasks[i] for i in keep], [pools[i] for i in keep]
    return setup


def unit_sphere_weights(d: int, rng: np.random.Generator, time_floor: float = 0.05) -> FloatArray:
    """A weight uniform on the positive part of the unit sphere, the time weight at least ``time_floor``.

    The time weight t is raised to ``time_floor |w_rest| / sqrt(1 - time_floor^2)`` when below it,
    so that ``t / |w| >= time_floor`` after normalizing.
    """
    w = np.abs(rng.standard_normal(d))
    rest = float(np.linalg.norm(w[:-1]))
    w[-1] = max(w[-1], time_floor * rest / np.sqrt(1.0 - time_floor**2) * (1.0 + 1e-9))
    return np.asarray(w / np.linalg.norm(w), dtype=np.float64)


def calibrated_beta(pool: Pool, users: list[FloatArray], accuracy: float = 0.9) -> float:
    """Boltzmann scale at which a median pair of the pool's candidates is answered right with ``accuracy``.

    The thesis tuned beta by hand for an accuracy of about 0.9 (6.3); here ``beta = ln(a / (1 - a))``
    over the median cost gap of all candidate pairs under the given user weights.
    """
    i, j = np.triu_indices(pool.n, k=1)
    gaps = np.concatenate([np.abs(pool.features[i] @ w - pool.features[j] @ w) for w in users])
    gap = float(np.median(gaps[gaps > 0])) if (gaps > 0).any() else 1.0
    return float(np.log(accuracy / (1.0 - accuracy)) / gap)
