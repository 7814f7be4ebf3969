"""Thesis 9.3: learning from corrections on a state lattice with simulated correctors.

A *set-up* is a lattice with its cost map and motion primitives and a pool of predefined
constraints: rectangles of cells with one weight each, penalties in narrow passages, mostly
rewards in open space (the thesis' 60 constraints). A *trial* draws 25 of them into hidden cell
weights ``w*`` (1 elsewhere; later rectangles overwrite earlier ones), fixes the motion weights
``u*`` (left turns heavily, right turns slightly penalised), draws training and test tasks
between lattice positions, and runs Algorithm 7 for ``K`` iterations from the uniform prior.
After every iteration it records the mean relative error over the training and the test tasks,
``Err / |Z|`` with ``Err`` of eq. 9.6, of the paths planned with the learned weights.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from shared.errors import PlanningError
from shared.lattice.graph import MotionGraph
from shared.learning.corrections.features import CorrectionFeatures, planner_weights
from shared.learning.corrections.learner import CorrectionsLearner
from shared.learning.corrections.users import OptimalCorrector, UniformCorrector
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner, Pose, Task

FloatArray = npt.NDArray[np.float64]
LEFT, RIGHT = 3.0, 1.3  # u* of left and right turns (arcs and turns in place); every other primitive 1


@dataclass(frozen=True, eq=False)
class Area:
    """One predefined constraint: the cells of a rectangle and their hidden weight."""

    cells: npt.NDArray[np.int64]
    weight: float
    narrow: bool


@dataclass
class Setup:
    graph: MotionGraph
    features: CorrectionFeatures
    planner: InProcessPlanner
    areas: list[Area]
    u_star: FloatArray
    positions: npt.NDArray[np.int64]  # lattice positions tasks are drawn from


def clearance(grid: OccupancyGrid, xy: FloatArray) -> FloatArray:
    """Distance in metres from each point to the nearest blocked map cell."""
    dist = ndimage.distance_transform_edt(~grid.blocked_mask()) * grid.resolution
    row, col = grid.world_to_cell(xy[:, 0], xy[:, 1])
    row, col = np.clip(row, 0, grid.rows - 1), np.clip(col, 0, grid.cols - 1)
    return np.asarray(dist, dtype=np.float64)[row, col]


def predefined_areas(
    grid: OccupancyGrid, features: CorrectionFeatures, n: int, rng: np.random.Generator, narrow_m: float = 0.9
) -> list[Area]:
    """``n`` rectangles of 1-3 m sides centred on random cells of ``M``.

    Where the centre is within ``narrow_m`` of an obstacle (a narrow passage) the area is a
    penalty, weight U[2, 5]; in open space it is a reward U[0.1, 0.6] with probability 0.7, else
    a penalty (the thesis: "narrow gaps might be blocked by penalty constraints while wide open
    areas are usually rewarded").
    """
    centres = features.cost_map.centres()
    picks = rng.choice(centres.shape[0], n, replace=False)
    gap = clearance(grid, centres[picks])
    out = []
    for k, c in zip(picks, gap, strict=True):
        sx, sy = rng.uniform(1.0, 3.0, 2)
        inside = np.all(np.abs(centres - centres[k]) <= [sx / 2, sy / 2], axis=1)
        narrow = bool(c < narrow_m)
        penalty = narrow or rng.random() >= 0.7
        weight = float(rng.uniform(2.0, 5.0) if penalty else rng.uniform(0.1, 0.6))
        out.append(Area(np.nonzero(inside)[0].astype(np.int64), weight, narrow))
    return out


def motion_user(features: CorrectionFeatures) -> FloatArray:
    """``u*``: left turns ``LEFT``, right turns ``RIGHT``, everything else 1 (thesis Fig. 9.2c)."""
    u = np.ones(features.n_motions)
    for i, name in enumerate(features.motion_names):
        if " left" in name:
            u[i] = LEFT
        elif " right" in name:
            u[i] = RIGHT
    return u


def build_setup(
    grid: OccupancyGrid, graph: MotionGraph, features: CorrectionFeatures, rng: np.random.Generator, areas: int = 60
) -> Setup:
    planner = InProcessPlanner(graph, features.matrix())
    # positions from which a robot standing still can start: those with out-edges at speed 0
    sps = graph.states_per_position
    has_out = np.diff(graph.indptr) > 0
    positions = np.nonzero(has_out.reshape(-1, sps).any(axis=1))[0]
    return Setup(
        graph, features, planner, predefined_areas(grid, features, areas, rng), motion_user(features), positions
    )


def hidden_cells(setup: Setup, picked: list[int]) -> FloatArray:
    """The hidden cell weights ``w*`` (|M|,): 1 on every cell, the weight of each picked area on its cells.

    Parameters
    ----------
    setup : Setup
        Holds the cost map and the predefined areas.
    picked : list of int
        Indices into ``setup.areas``, in order: a later area overwrites an earlier one's cells.

    Returns
    -------
    array (|M|,)
        ``w*_j``, the cost factor of cell ``j`` (1: neutral, above 1: a penalty, below 1: a reward).
    """
    w = np.ones(setup.features.n_cells)
    for i in picked:
        w[setup.areas[i].cells] = setup.areas[i].weight
    return w


def random_tasks(setup: Setup, n: int, rng: np.random.Generator, min_m: float = 6.0, prefix: str = "t") -> list[Task]:
    """``n`` start-goal pairs of lattice positions at least ``min_m`` apart that the planner connects."""
    xy = setup.graph.position_xy
    tasks: list[Task] = []
    zero = np.zeros(setup.planner.dim)
    while len(tasks) < n:
        a, b = rng.choice(setup.positions, 2, replace=False)
        if np.hypot(*(xy[a] - xy[b])) < min_m:
            continue
        t = Task(f"{prefix}{len(tasks)}", Pose(*xy[a]), Pose(*xy[b]))
        try:
            setup.planner.plan(t, zero)
        except PlanningError:  # an unreachable pair is simply redrawn
            continue
        tasks.append(t)
    return tasks


@dataclass
class TrialRecord:
    label: str
    train: list[float] = field(default_factory=list)  # mean relative error per iteration 0..K
    test: list[float] = field(default_factory=list)
    corrections: int = 0
    fine: int = 0
    fallbacks: int = 0
    update_s: list[float] = field(default_factory=list)
    query_s: list[float] = field(default_factory=list)


def mean_error(setup: Setup, user: OptimalCorrector, tasks: list[Task], v: FloatArray) -> float:
    """``Err(Z, w, u) / |Z|`` (eq. 9.6): the mean over ``tasks`` of ``c(P_j, w*, u*) / c(P*_j, w*, u*) - 1``.

    Parameters
    ----------
    setup : Setup
        The lattice planner on the corrections features.
    user : OptimalCorrector
        Holds the hidden weights ``[w*, u*]`` and the optimal paths ``P*_j``.
    tasks : list of Task
        The tasks ``Z`` (training or test).
    v : array
        The learned weights as the planner takes them, ``[w, u - 1]``; ``P_j`` is optimal for them.

    Returns
    -------
    float
        The mean relative error, dimensionless (0: every path optimal for the user).
    """
    [paths] = setup.planner.plan_batch(tasks, v[None, :])
    return float(np.mean([user.error(setup.planner, t, p) for t, p in zip(tasks, paths, strict=True)]))


def run_trial(
    setup: Setup,
    *,
    label: str,
    method: str,
    lam: float,
    user_kind: str,
    n_train: int,
    n_test: int,
    constraints: int,
    iterations: int,
    rng: np.random.Generator,
    learner_rng: np.random.Generator | None = None,
    revisit: bool = False,
) -> TrialRecord:
    """One run of Algorithm 7 (as printed: tasks found fine are not revisited, unless ``revisit``).

    ``rng`` draws the hidden weights and tasks; ``learner_rng`` (default: ``rng``) the sampled tasks
    and the uniform user's weights, so that configurations can share a trial's user and tasks.
    """
    picked = [int(i) for i in rng.choice(len(setup.areas), constraints, replace=False)]
    w_star = hidden_cells(setup, picked)
    kind = OptimalCorrector if user_kind == "optimal" else UniformCorrector
    user = kind(w_star, setup.u_star)
    train = random_tasks(setup, n_train, rng, prefix="train")
    test = random_tasks(setup, n_test, rng, prefix="test")
    learner = CorrectionsLearner(setup.features, method=method, lam=lam, eps=user.tol)
    state = learner.start(len(train))
    rng = learner_rng or rng
    rec = TrialRecord(label)
    for k in range(iterations + 1):
        v = state.weights()
        rec.train.append(mean_error(setup, user, train, v))
        rec.test.append(mean_error(setup, user, test, v))
        if k == iterations:
            break
        t0 = time.perf_counter()
        shown = learner.propose(state, setup.planner, train, rng)
        rec.query_s.append(time.perf_counter() - t0)
        if shown is None:
            continue  # Z is empty: the weights stay, the error is carried forward
        q = user.correct(setup.planner, train[shown.task_index], shown.path, (state.w, state.u), rng)
        rec.corrections += q is not None
        rec.fine += q is None
        t0 = time.perf_counter()
        state = learner.update(state, shown, q)
        if q is not None:
            rec.update_s.append(time.perf_counter() - t0)
            if revisit:
                state = learner.revisit(state, setup.planner, train)
    rec.fallbacks = user.fallbacks if isinstance(user, UniformCorrector) else 0
    assert np.all(planner_weights(state.w, state.u) >= 0)
    return rec
