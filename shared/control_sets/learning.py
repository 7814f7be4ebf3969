"""Learning a driving style (thesis 8.2.5) and the lattices and plans of a style.

:func:`learn_style` is the whole of 8.2.5: estimate ``w_hat`` from the demonstrations (eq. 8.11),
compute the trajectories of every connection for ``w_hat`` (eq. 8.2) and the MKSCS of the lattice
they span (eq. 8.14). Theorem 1: the pair solves eq. 8.13. The style it returns is the document of
:mod:`shared.control_sets.style`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from shared.control_sets.demonstrations import Demonstration, Estimate, Pooling, estimate_weights
from shared.control_sets.lattice import LatticeBuilder, StyleLattice
from shared.control_sets.mkscs import ControlSetSolution, solve_mkscs
from shared.control_sets.spanning import neighbourhood_graph
from shared.control_sets.style import DrivingStyle, style_rows
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import Cancelled, InvalidInput, PlanningError
from shared.maps.grid import OccupancyGrid
from shared.planning import InProcessPlanner, Task
from shared.rules.features import explicit_feature_matrix


def full_lattice(builder: LatticeBuilder, w: npt.ArrayLike) -> StyleLattice:
    """The lattice of every feasible connection with its trajectory optimal for ``w`` (``(B, w)``)."""
    member, cost = builder.library.optimal_members(w)
    return builder.build(np.isfinite(cost), member)


def control_set_lattice(
    style: DrivingStyle, grid: OccupancyGrid, control_set: str, *, footprint_radius_m: float = 0.3
) -> StyleLattice:
    """The lattice a robot type of ``style`` plans on: its learned set or the full set, with rule geometry.

    ``learned``: the connections ``E`` of the style, each with its stored member (eq. 8.13);
    ``full``: every feasible connection ``B`` with the member optimal for ``w_hat`` (eq. 8.2), the
    baseline whose paths ``E``'s are within ``tau(E)`` of (eq. 3.1, on the neighbourhood). Edge
    durations are the trajectories' travel times ``T`` (s); primitives carry the geometry that
    :func:`shared.rules.features.feature_matrix` needs, so rule weights are learned unchanged.
    """
    builder = LatticeBuilder(grid, style.library(), footprint_radius_m=footprint_radius_m)
    if control_set == "learned":
        return style.lattice(grid, builder=builder)
    if control_set == "full":
        member, cost = builder.library.optimal_members(style.weights)
        return builder.build(np.isfinite(cost), member, with_primitives=True)
    raise InvalidInput("control_set", "learned or full", control_set)


def style_planner(lattice: StyleLattice) -> InProcessPlanner:
    """An in-process planner on a style lattice without rules (costs are passed per plan)."""
    g = lattice.graph
    return InProcessPlanner(
        g, explicit_feature_matrix(np.zeros((g.n_edges, 0)), np.zeros(0, dtype=np.int64), g.edge_duration)
    )


def plan_style(
    planner: InProcessPlanner,
    lattice: StyleLattice,
    task: Task,
    w: npt.ArrayLike,
    *,
    costs: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.int64]:
    """Edges of the path of ``task`` that minimises ``sum_e phi(T_e) . w`` on ``lattice`` (eqs. 8.4-8.5).

    ``costs`` are :meth:`StyleLattice.edge_costs` of ``w`` when already computed (one mat-vec per
    weight, shared by every plan with that weight, as :meth:`InProcessPlanner.plan_batch` does). Only
    the search runs (:meth:`InProcessPlanner.path_edges`): no :class:`PlanResult` is assembled.
    """
    c = lattice.edge_costs(w) if costs is None else costs
    edges, _ = planner.path_edges(
        task.task_id, sources=planner.resolve_start(task), targets=planner.resolve_goal(task), costs=c
    )
    return edges


def learn_style(
    name: str,
    grid: OccupancyGrid,
    demonstrations: list[Demonstration],
    *,
    library: TrajectoryLibrary,
    k: int,
    rng: np.random.Generator,
    samples: int = 10,
    sigma_hat: float = 0.05,
    pooling: Pooling = "joint",
    time_limit_s: float = 60.0,
    max_variables: int | None = None,
    builder: LatticeBuilder | None = None,
    gone: Callable[[], str | None] | None = None,
) -> tuple[DrivingStyle, Estimate, ControlSetSolution]:
    """Learn a driving style from demonstrations on ``grid`` (module docstring); ``time_limit_s`` and
    ``max_variables`` go to :func:`~shared.control_sets.mkscs.solve_mkscs`. A demonstration the
    planner cannot plan on ``grid`` (a start off the map) raises its :class:`PlanningError` with the
    field ``demonstrations[i].start`` (or ``.goal``).

    ``gone`` is asked before each lattice, each planned drive and the control-set program: once it
    answers why the caller is gone (not ``None``), learning stops with :class:`Cancelled`.
    """

    def check() -> None:
        why = gone() if gone is not None else None
        if why is not None:
            raise Cancelled(f"learning style {name}", why)

    check()
    b = builder or LatticeBuilder(grid, library)
    tasks = [Task(f"demo-{i}", d.start, d.goal) for i, d in enumerate(demonstrations)]

    def optimal_features(w: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        check()
        lat = full_lattice(b, w)
        planner = style_planner(lat)
        costs = lat.edge_costs(w)
        drives = []
        for t in tasks:
            check()
            drives.append(lat.features[plan_style(planner, lat, t, w, costs=costs)].sum(axis=0))
        return np.stack(drives)

    try:
        est = estimate_weights(
            demonstrations, optimal_features, samples=samples, sigma_hat=sigma_hat, rng=rng, pooling=pooling
        )
    except PlanningError as exc:  # named by its demonstration, not by the task made of it
        raise _demonstration_error(exc, [t.task_id for t in tasks]) from None
    check()
    graph = neighbourhood_graph(library, est.weights)
    sol = solve_mkscs(graph, k, time_limit_s=time_limit_s, max_variables=max_variables)
    style = DrivingStyle(
        name=name,
        neighbourhood=library.neighbourhood,
        family=library.family,
        weights=(float(est.weights[0]), float(est.weights[1]), float(est.weights[2])),
        k=k,
        connections=style_rows(library, sol.chosen, graph.member),
        t_error=sol.t_error,
        solver={
            "method": sol.method,
            "status": sol.status,
            "bound": sol.bound,
            "gap": sol.gap,
            "greedy_t_error": sol.greedy_t_error if math.isfinite(sol.greedy_t_error) else None,
            "cover_t_error": sol.cover_t_error if math.isfinite(sol.cover_t_error) else None,  # None: no better
            "seconds": round(sol.seconds, 3),
        },
        demonstrations=tuple(demonstrations),
        estimate={
            "samples": samples,
            "sigma_hat": sigma_hat,
            "pooling": pooling,
            "effective_samples": round(est.effective_samples, 3),
        },
    )
    return style, est, sol


def _demonstration_error(exc: PlanningError, task_ids: list[str]) -> PlanningError:
    """The planner's error about the task of demonstration ``i``, with the field ``demonstrations[i].<end>``."""
    if exc.task_id not in task_ids:
        return exc
    i = task_ids.index(exc.task_id)
    message = exc.message.removeprefix(f"task {exc.task_id}: ")
    named = PlanningError(f"demonstrations[{i}]: {message}", task_id=exc.task_id, end=exc.end)
    named.field = f"demonstrations[{i}].{exc.end or 'goal'}"
    return named
