"""The specifications and set-ups of the chapter 6 and 7 experiments: rules designed along the tasks.

The thesis' chapter 6 specifications were drawn by users on an industrial layout (26, 41 and 52
constraints, a road counting two); its *Mobile* specification of 7.4 had 18 areas. Here each is
designed along the set-up's tasks' corridors (:mod:`shared.experiments.corridors`): chapter 6 in
the study's proportions of roads, avoid and speed zones (:func:`~shared.experiments.corridors.study_mix`),
violations counted in edges (6.2.1: "how many edges of each constraint are traversed"); Mobile
18 avoid-zone areas whose features are the metres driven inside (7.4: "the length of path P in
the i-th constraint"), so a weight is seconds per metre.

Chapter 6 learns constraint weights with the time weight fixed to 1 (specification revision,
Problem 3): penalties in ``[0, lambda w_max]`` with ``w_max`` the largest Lemma 2 bound
``t(P_inf)`` of the tasks, rewards in ``[l_i, 0]`` (5.2.2); chapter 7 learns all weights including
time's. The thesis bounds chapter 6's weights by some ``w_max`` without its value; with Lemma 2's
(``lambda = 1``) one violating edge may cost a whole path's time, so nearly every weight of the
box obeys every rule and one region holds most of its volume, while the thesis' users' paths
often differ from the initial one (6.3.1: "the algorithm takes longer to initially show
P^user"). ``lambda`` = :data:`LAMBDA` is the middle scale of Table 4.3 (Experiment 2), where
violations are sometimes worth it and learning is hardest (``I_10% = 8-9``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from shapely.ops import unary_union

from shared.errors import PrefleetError
from shared.experiments.corridors import corridors, design_spec
from shared.experiments.probabilistic import PlannerOracle, presampled_pool
from shared.lattice.graph import MotionGraph
from shared.learning.probabilistic.candidates import Pool
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.rules.features import feature_matrix
from shared.rules.measure import FeatureMode
from shared.rules.model import RuleKind, Spec
from shared.sites.site import Site

FloatArray = npt.NDArray[np.float64]
LAMBDA = 0.05


def coverage(site: Site, spec: Spec) -> float:
    """Share of the map's free area inside at least one rule (the thesis quotes 33 %, 40 % and 73 %)."""
    g = site.grid
    rows, cols = np.nonzero(g.cells == 0)  # bottom row first
    if rows.size == 0 or not spec.rules:
        return 0.0
    x = g.origin[0] + (cols + 0.5) * g.resolution
    y = g.origin[1] + (rows + 0.5) * g.resolution
    union = unary_union([r.polygon for r in spec.rules])
    return float(np.mean(shapely.contains_xy(union, x, y)))


@dataclass
class Setup:
    """One specification on the roadmap with its tasks and, per task, a pre-sampled pool."""

    name: str
    spec: Spec
    planner: InProcessPlanner
    tasks: list[Task]
    lower: FloatArray
    upper: FloatArray
    pools: list[Pool]
    coverage: float
    initial: FloatArray | None  # the first current weight (w0 of 5.2.2 with time 1), None: the prior's start

    def oracle(self, task: int) -> PlannerOracle:
        return PlannerOracle(self.planner, self.tasks[task], self.lower, self.upper, self.initial)

    def add_paths(self, task: int, weights: FloatArray) -> None:
        """Put the optimal paths of ``weights`` (k x D) in the task's pool, not their weights (no volume)."""
        oracle = self.oracle(task)
        self.pools[task] = self.pools[task].extended(oracle.optimal(np.atleast_2d(weights)))


def longest_tasks(planner: InProcessPlanner, tasks: tuple[Task, ...], n: int) -> list[Task]:
    """The ``n`` drivable tasks of the longest fastest paths, no two between the same two points."""
    timed = []
    for t in tasks:
        try:
            timed.append((planner.plan(t, np.zeros(planner.dim)).travel_time, t))
        except PrefleetError:
            continue
    out: list[Task] = []
    seen: set[frozenset[tuple[float, float]]] = set()
    for _, t in sorted(timed, key=lambda x: -x[0]):
        ends = frozenset({(t.start.x, t.start.y), (t.goal.x, t.goal.y)})
        if ends not in seen:
            seen.add(ends)
            out.append(t)
        if len(out) == n:
            break
    return out


def build_setup(
    site: Site,
    graph: MotionGraph,
    *,
    mix: dict[RuleKind, int],
    mode: FeatureMode,
    n_tasks: int,
    rng: np.random.Generator,
    presample: int,
    revision: bool,
    lam: float = LAMBDA,
) -> Setup:
    """Tasks, a specification designed along them, bounds and pools (module docstring).

    Each pool holds the non-equivalent paths of ``presample`` prior draws and the first current
    path; ``revision`` fixes the time weight to 1 and bounds penalties by ``lam w_max``, else
    weights lie in ``[0, 1]`` with time's at least 0.05.
    """
    bare = InProcessPlanner(graph, feature_matrix(graph, Spec((), "none"), mode=mode))
    tasks = longest_tasks(bare, site.tasks, n_tasks)
    spec = design_spec(bare, corridors(bare, tasks), mix, rng, grid=site.grid, name="rule")
    planner = InProcessPlanner(graph, feature_matrix(graph, spec, mode=mode))
    f = planner.features
    d = planner.dim
    initial: FloatArray | None = None
    if revision:
        hard = np.where(f.signs > 0, np.inf, 0.0)
        w_max = max(planner.plan(t, hard).travel_time for t in tasks)  # Lemma 2, the largest over the tasks
        lower = np.append(np.where(f.signs > 0, 0.0, f.lower), 1.0)
        upper = np.append(np.where(f.signs > 0, lam * w_max, 0.0), 1.0)
        initial = np.where(np.append(f.signs, 1) > 0, upper, lower)
    else:
        lower, upper = np.append(np.zeros(d), 0.05), np.ones(d + 1)
    name = f"{d} constraints" if revision else f"{d} areas"
    setup = Setup(name, spec, planner, tasks, lower, upper, [], coverage(site, spec), initial)
    for i in range(len(tasks)):
        oracle = setup.oracle(i)
        pool = presampled_pool(oracle, presample, rng)
        start = oracle.prior.start(rng) if initial is None else initial
        setup.pools.append(pool.extended(oracle.optimal(start[None, :])))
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
